"""TAMP on the roboharness_lh stages in its object set (lab/bench/tamp_lh.py): the cases name
only objects TAMP knows and predicates of their classes; in the simulator (slow) it solves a
stage of each kind on one placement seed and refuses the out-of-set stages before acting."""

from __future__ import annotations

import pytest

from lab.bench.tamp_lh import _B, LH_CASES, LH_REFUSALS, _on, lh_rows, refusal_rows
from policies.tamp.knowledge import default_object_table
from sim.lh_suite import lh_tasks
from sim.subtasks import Subtask


def test_every_lh_case_moves_only_objects_of_the_tamp_set() -> None:
    """Or closes a drawer of a fixture it models, whose front it can find (push-shut)."""
    table = default_object_table()
    for case in LH_CASES:
        for st in case.subtasks:  # or one the case adds from its perceived shape (domain extension)
            if st.skill == "close":
                owner = st.obj.rsplit("_", 2)[0]
                spec = table.fixtures[table.fixture_type(owner) or ""].regions[st.obj[len(owner) + 1:]]
                assert spec.front_height is not None and spec.slide is not None, (case.name, st.obj)
                continue
            assert table.object_type(st.obj) is not None or st.obj in case.shape_types, (case.name, st.obj)


def test_every_lh_case_is_measured_on_its_class_and_checks_its_stages() -> None:
    classes = {t.name: t for t in lh_tasks()}
    for case in LH_CASES + LH_REFUSALS:
        task = classes[case.task]
        goal = {p for stage in task.stages for p in stage}
        assert set(case.stage_predicates) <= goal, case.name
    # the two-bowl plate stage is judged by the class's own plate-area predicates, not by the stack
    lh01 = next(c for c in LH_CASES if c.name.startswith("lh01_s3"))
    assert "(On akita_black_bowl_1 kitchen_table_plate_area)" in lh01.stage_predicates


def test_the_cards_measured_rows_are_the_lh_cases_subtasks() -> None:
    """The TAMP card's per_subtask rows (what routing weighs as 'measured on this subtask') are written by
    ``lh_rows --card`` from a run of these cases: each names a case's subtask in its class's scene."""
    from core.paths import POLICY_CARDS_DIR
    from lab.bench.tamp_lh import card_rows
    from policies.cards import load_card

    card = load_card(POLICY_CARDS_DIR / "tamp.md")
    rows = [
        r.model_dump(include={"scene", "skill", "object", "target"}) for r in card.historical_statistics.per_subtask
    ]
    ran = [{"case": c.name, "trials": 1, "successes": 1} for c in LH_CASES]
    cases = [{k: r[k] for k in ("scene", "skill", "object", "target")} for r in card_rows(ran)]
    assert rows and all(r in cases for r in rows)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lh06_s2_bowl_from_open_drawer_to_plate", "lh03_s2_bowl_from_stove_to_plate",
                                  "lh09_s1_side_bowl_on_cabinet", "lh03_bowl_from_cabinet_to_plate",
                                  "lh07_s4_wine_on_rack", "lh02_s3_filled_pan_on_stove",
                                  "lh02_s1_pudding_beside_centred_butter"])
def test_tamp_solves_an_lh_stage_on_one_placement(name: str) -> None:
    case = next(c for c in LH_CASES if c.name == name)
    row = lh_rows(range(1), (case,))[0]
    assert row["successes"] == 1, row


@pytest.mark.slow
def test_tamp_refuses_the_out_of_set_lh_stages_before_acting() -> None:
    rows = refusal_rows(range(1))
    assert all(r["refused_before_acting"] == 1 for r in rows), [r for r in rows if not r["refused_before_acting"]]


@pytest.mark.slow
def test_tamp_unfolds_an_elbow_the_stove_knob_turn_left_at_its_stop() -> None:
    """lh07 seed 1 with the shipped bc_articulated: its knob turn ends with the elbow (joint 4) at its stop
    and the hand 24 cm from the base. Homing from there had 137 of 400 actions clipped at the joints and
    the cream cheese timed out; moving the hand straight out first unfolds the elbow."""
    from policies.registry import load_policy
    from policies.runner import run_policy
    from policies.tamp import TampPolicy
    from sim.session import create_session
    from sim.suites import get_task

    session = create_session(get_task("roboharness_lh", "lh07_stove_bowl_wine"), seed=1)
    try:
        steps = [(TampPolicy(), _on(_B + "1", "flat_stove_1_cook_region", "put the bowl on the stove")),
                 (load_policy("bc_articulated"), Subtask("turn_on", "flat_stove_1", None, "turn on the stove"))]
        for policy, subtask in steps:
            assert run_policy(session, policy, subtask, 400, record=False, finish_steps=60).success
        tamp = TampPolicy()
        r = run_policy(session, tamp, _on("cream_cheese_1", _B + "1", "put the cream cheese in the bowl"), 400,
                       record=False, finish_steps=60)
        assert r.success, (r.failure_reason, r.safety, tamp.report()["events"][:3])
    finally:
        session.close()
