"""The handoff benchmark's parts that need no long simulation: pairs, report maths, snapshots."""

from __future__ import annotations

import numpy as np
import pytest

from lab.handoff.pairs import ALL_PAIRS, LH_PAIRS, get_pair
from lab.handoff.report import CONDITIONS, mcnemar_exact, report_from_records


def _rec(pair: str, seed: int, outcome: dict[str, bool], a_source: str = "tamp") -> dict:
    conds = {c: {"success": v, "start_support": 0.1} for c, v in outcome.items()}
    conds["bridged"]["bridge"] = {"estimator": "rank_svm", "build_ms": 20.0 + seed, "retrieval_ms": 10.0,
                                  "reached": True}
    return {"pair": pair, "seed": seed, "evaluable": True, "a_source": a_source, "conditions": conds}


def test_every_lh_pair_is_two_consecutive_stages_of_its_class() -> None:
    from sim.lh_suite import lh_tasks

    stages = {t.name: [set(s) for s in t.stages] for t in lh_tasks()}
    for pair in LH_PAIRS.values():
        order = [next(i for i, s in enumerate(stages[pair.task]) if step.subtask.predicate in s)
                 for step in pair.setup]
        b_stage = next(i for i, s in enumerate(stages[pair.task]) if pair.second.predicate in s)
        assert order == sorted(order) and b_stage in (order[-1], order[-1] + 1), pair.key
        assert pair.second_policy != "privileged_expert"


def test_unknown_pair_names_the_known_ones() -> None:
    from core.errors import NotFound

    with pytest.raises(NotFound) as err:
        get_pair("lh99")
    assert "lh07" in str(err.value.to_dict() if hasattr(err.value, "to_dict") else err.value)
    assert set(LH_PAIRS) <= set(ALL_PAIRS)


def test_exact_mcnemar_matches_the_binomial_tail() -> None:
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(6, 0) == pytest.approx(2 / 64)
    assert mcnemar_exact(3, 3) == 1.0
    assert mcnemar_exact(1, 8) == mcnemar_exact(8, 1)


def test_report_rates_intervals_and_the_bridge_verdict() -> None:
    pair = get_pair("lh07")
    recs = [_rec("lh07", s, {"direct": False, "bridged": s < 9, "nearest": s < 5, "default": True})
            for s in range(10)]
    recs.append({"pair": "lh07", "seed": 10, "evaluable": False, "conditions": {}})
    rep = report_from_records([pair], recs)
    rows = {r["condition"]: r for r in rep.rows}
    assert [r["condition"] for r in rep.rows] == list(CONDITIONS)
    assert rows["bridged"]["successes"] == 9 and rows["bridged"]["n"] == 10
    assert rows["direct"]["ci95_high"] < 0.35 and rows["default"]["ci95_low"] > 0.65
    assert rows["direct"]["not_evaluable"] == 1
    text = " ".join(rep.notes)
    assert "(met)" in text and "9 seeds only bridged" in text
    assert rep.figures["construction.build_p50_ms"] == pytest.approx(24.5)


def test_report_counts_the_bridges_that_were_not_needed() -> None:
    recs = [_rec("lh07", s, {"direct": True, "bridged": True, "nearest": True, "default": True}) for s in range(4)]
    recs[1]["conditions"]["bridged"]["bridge"]["needed"] = False
    rows = {r["condition"]: r for r in report_from_records([get_pair("lh07")], recs).rows}
    assert rows["bridged"]["bridge_not_needed"] == 1 and rows["direct"]["bridge_not_needed"] == 0


def test_report_names_bridges_that_could_not_be_built_and_a_vacuous_target() -> None:
    recs = [_rec("lh05", s, {"direct": False, "bridged": False, "nearest": False, "default": False}) for s in range(3)]
    for r in recs:
        r["conditions"]["bridged"]["bridge"] = {"estimator": "rank_svm", "error": "UnknownPolicy: no trajectories"}
    text = " ".join(report_from_records([get_pair("lh05")], recs).notes)
    assert "3 of 3 bridges" in text and "UnknownPolicy" in text
    assert "not assessable" in text and "(met)" not in text


def test_report_says_when_a_pair_has_no_real_mismatch() -> None:
    pair = get_pair("lh01")
    recs = [_rec("lh01", s, {"direct": s % 2 == 0, "bridged": s % 2 == 0, "nearest": True, "default": s % 2 == 0},
                 a_source="privileged_expert" if s == 0 else "bc_articulated") for s in range(8)]
    text = " ".join(report_from_records([pair], recs).notes)
    assert "no real start-state mismatch" in text
    assert "privileged expert on 1/8 seeds" in text


@pytest.mark.sim
def test_snapshot_restore_replays_the_same_physics() -> None:
    from lab.handoff.snapshot import SessionSnapshot
    from sim.session import create_session
    from sim.suites import get_task

    session = create_session(get_task("roboharness_lh", "lh07_stove_bowl_wine"), seed=3)
    try:
        rng = np.random.default_rng(0)
        for _ in range(10):
            session.step(rng.uniform(-0.5, 0.5, 7))
        snap = SessionSnapshot.take(session)
        actions = rng.uniform(-0.5, 0.5, (15, 7))
        actions[:, 6] = 1.0  # close the hand: the gripper's integrated command must be restored too
        first = [session.step(a) for a in actions][-1]
        snap.restore(session)
        assert session.step_count == 10
        second = [session.step(a) for a in actions][-1]
        np.testing.assert_allclose(second.robot_state, first.robot_state, atol=1e-9)
        for name, pose in first.perception.items():  # perception noise draws the same after a restore
            np.testing.assert_allclose(second.perception[name].position, pose.position, atol=1e-9)
    finally:
        session.close()


def test_weights_fingerprint_changes_when_a_weight_file_changes(tmp_path, monkeypatch) -> None:
    from lab.handoff import run
    from lab.handoff.run import weights_fingerprint

    monkeypatch.setattr(run, "WEIGHTS_DIR", tmp_path)
    (tmp_path / "bc_articulated.pt").write_bytes(b"one")
    before = weights_fingerprint(["tamp", "bc_articulated"])
    assert weights_fingerprint(["bc_articulated", "tamp", "tamp"]) == before  # order and repeats do not matter
    (tmp_path / "bc_articulated.pt").write_bytes(b"two")
    assert weights_fingerprint(["tamp", "bc_articulated"]) != before
