"""TAMP on the roboharness_lh subtasks inside its object set: rows of the policies benchmark.

    lh_rows(seeds)                -> row dicts, one per case (same keys as bench_rows.tamp_rows)
    python -m lab.bench.tamp_lh [--seeds N] [--cases a,b]

Each case is one pick-and-place stage of a roboharness_lh class that TAMP's object set covers (akita
bowls, plate, cream cheese; stove, cabinet top, drawer), measured from the class's own initial
placement (LIBERO samples it per seed) and, where the stage follows others, after those stages.
Earlier stages inside TAMP's set are done by TAMP itself (as an agent would chain them); stages
outside it are scene set-up: an open drawer is written into the joint the way the learned policies'
demonstrations start (``lab.train.dataset.set_joints``), the stove knob is turned by the
privileged expert. A seed whose set-up fails counts as a failure of the case, never as skipped.
Success is the subtask's LIBERO predicate, plus the class's own stage predicates where a case names
them (two bowls over the plate area, the bowl still on the stove).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.split import assert_dev_starts
from lab.expert.expert import PrivilegedExpert
from lab.train.dataset import HOLD_OPEN, set_joints
from policies.cards import kind_of
from policies.runner import run_policy
from policies.tamp import TampPolicy
from policies.tamp.knowledge import instance_type, shipped_with
from sim.lh_suite import lh_tasks
from sim.libero_setup import ensure_libero
from sim.regions import ZONE
from sim.session import create_session
from sim.subtasks import Subtask
from tools.evolution.trigger import type_from_shape

TOP = "wooden_cabinet_1_top_region"
_B = "akita_black_bowl_"
_OTHER_ZONE = "kitchen_table_other_bowl_init_region"
_OPEN_TOP = ("joints", ("wooden_cabinet_1_top_level", -0.16, -0.145))  # Open needs < -0.14; range -0.16


def _on(obj: str, target: str, text: str) -> Subtask:
    return Subtask("pick_place_on", obj, target, text)


def _in(obj: str, target: str, text: str) -> Subtask:
    return Subtask("pick_place_in", obj, target, text)


@dataclass(frozen=True)
class LhCase:
    """One measured stage: ``prepare`` runs first ((who, what): "tamp"/"expert" with a Subtask,
    "joints" with (joint, low, high), or "fill" with (container, ((object, offset in the container's
    frame), ...)): objects set in it as an earlier policy leaves them); then TAMP runs ``subtasks``
    in order; ``stage_predicates`` must hold at the end as well. ``shape_types``: instances outside
    the shipped set whose type TAMP gets from their perceived shape first, as the agent's domain
    extension gives it (tools/evolution/trigger.type_from_shape)."""

    name: str
    task: str
    subtasks: tuple[Subtask, ...]
    prepare: tuple[tuple[str, Any], ...] = ()
    stage_predicates: tuple[str, ...] = ()
    max_steps: int = 700
    shape_types: tuple[str, ...] = ()


LH_CASES: tuple[LhCase, ...] = (
    LhCase("lh01_s2_middle_bowl_in_open_drawer", "lh01_drawer_bowls",
           (_in(_B + "3", TOP, "place the middle bowl inside the top drawer"),), (_OPEN_TOP,)),
    LhCase("lh01_s3_remaining_bowls_on_plate", "lh01_drawer_bowls",
           (_on(_B + "2", "plate_1", "place the bowl on the plate"),
            _on(_B + "1", _B + "2", "place the other bowl on the plate (stacked)")),
           (_OPEN_TOP, ("tamp", _in(_B + "3", TOP, "place the middle bowl inside the top drawer"))),
           ("(On akita_black_bowl_2 kitchen_table_plate_area)", "(On akita_black_bowl_1 kitchen_table_plate_area)",
            f"(In akita_black_bowl_3 {TOP})")),
    # not a stage of lh03 (its bowl goes onto the ramekin, outside the set) but the same high pick:
    # a bowl standing on the cabinet, whose rim is above the default transport height
    LhCase("lh03_bowl_from_cabinet_to_plate", "lh03_stack_ramekin",
           (_on(_B + "1", "plate_1", "place the bowl on the cabinet onto the plate"),)),
    LhCase("lh03_s2_bowl_from_stove_to_plate", "lh03_stack_ramekin",
           (_on(_B + "2", "plate_1", "place the bowl on the stove onto the plate"),)),
    LhCase("lh05_s1_bowl_in_open_drawer", "lh05_drawer_ketchup",
           (_in(_B + "1", TOP, "place the bowl in the top drawer"),)),
    LhCase("lh05_s2_close_drawer_with_bowl", "lh05_drawer_ketchup", (Subtask("close", TOP, None, "close the drawer"),),
           (("tamp", _in(_B + "1", TOP, "place the bowl in the top drawer")),), (f"(In akita_black_bowl_1 {TOP})",)),
    LhCase("lh06_s2_bowl_from_open_drawer_to_plate", "lh06_open_drawer_retrieve",
           (_on(_B + "1", "plate_1", "retrieve the bowl from the open drawer and place it on the plate"),)),
    LhCase("lh07_s1_bowl_on_stove", "lh07_stove_bowl_wine",
           (_on(_B + "1", "flat_stove_1_cook_region", "place the bowl on the stove"),)),
    LhCase("lh07_s3_cream_cheese_on_bowl", "lh07_stove_bowl_wine",
           (_on("cream_cheese_1", _B + "1", "place the cream cheese on the bowl"),),
           (("tamp", _on(_B + "1", "flat_stove_1_cook_region", "place the bowl on the stove")),
            ("expert", Subtask("turn_on", "flat_stove_1"))),
           ("(On akita_black_bowl_1 flat_stove_1_cook_region)",)),
    LhCase("lh07_s4_wine_on_rack", "lh07_stove_bowl_wine",
           (_on("wine_bottle_1", "wine_rack_1_top_region", "place the wine on the rack"),),
           shape_types=("wine_bottle_1",)),
    # lh02's first stage, both ways it arises: TAMP loads both; or bc_pickplace has set the butter at
    # the pan's centre (where its demonstrations put it, measured 4 mm from the origin), and the pudding
    # fits only once TAMP has moved the butter to one side.
    LhCase("lh02_s1_butter_and_pudding_in_pan", "lh02_pan_stove",
           (_on("butter_1", "chefmate_8_frypan_1", "place the butter in the pan"),
            _on("chocolate_pudding_1", "chefmate_8_frypan_1", "place the chocolate pudding in the pan"))),
    LhCase("lh02_s1_pudding_beside_centred_butter", "lh02_pan_stove",
           (_on("chocolate_pudding_1", "chefmate_8_frypan_1", "place the chocolate pudding in the pan"),),
           (("fill", ("chefmate_8_frypan_1", (("butter_1", (0.004, 0.0, 0.03)),))),),
           ("(On butter_1 chefmate_8_frypan_1)",)),
    # lh02's last stage: the pan as bc_pickplace leaves it (butter and pudding side by side in it), the
    # stove turned on by the privileged expert; carried by its handle with both still in it.
    LhCase("lh02_s3_filled_pan_on_stove", "lh02_pan_stove",
           (_on("chefmate_8_frypan_1", "flat_stove_1_cook_region", "finally place the pan on the stove"),),
           (("fill", ("chefmate_8_frypan_1", (("butter_1", (0.0, -0.022, 0.03)),
                                               ("chocolate_pudding_1", (0.0, 0.024, 0.035))))),
            ("expert", Subtask("turn_on", "flat_stove_1"))),
           ("(On butter_1 chefmate_8_frypan_1)", "(On chocolate_pudding_1 chefmate_8_frypan_1)",
            "(TurnOn flat_stove_1)")),
    LhCase("lh09_s1_side_bowl_on_cabinet", "lh09_side_center_bowls",
           (_on(_B + "1", "wooden_cabinet_1_top_side", "place the side bowl on the cabinet"),)),
    LhCase("lh09_s2_center_bowl_on_plate", "lh09_side_center_bowls",
           (_on(_B + "2", "plate_1", "place the center bowl on the plate"),),
           (("tamp", _on(_B + "1", "wooden_cabinet_1_top_side", "place the side bowl on the cabinet")),),
           ("(On akita_black_bowl_1 wooden_cabinet_1_top_side)",)),
    LhCase("lh10_s3_other_bowl_on_cabinet", "lh10_swap_bowl_popcorn",
           (_on(_B + "2", "wooden_cabinet_1_top_side", "collect the other bowl on the cabinet"),)),
    # The swap as the scripted agent plans it: the other bowl goes to the cabinet first, which frees
    # its table zone as the buffer; the left bowl waits there while the popcorn (outside TAMP's set:
    # the expert moves it) takes the bowl's zone; then the bowl goes to the popcorn's zone.
    LhCase("lh10_buffer_left_bowl_to_free_zone", "lh10_swap_bowl_popcorn",
           (_on(_B + "1", _OTHER_ZONE, "move the left bowl to the free table zone"),),
           (("tamp", _on(_B + "2", "wooden_cabinet_1_top_side", "collect the other bowl on the cabinet")),)),
    LhCase("lh10_s1_left_bowl_to_popcorn_zone", "lh10_swap_bowl_popcorn",
           (_on(_B + "1", "kitchen_table_popcorn_init_region", "put the left bowl where the popcorn was"),),
           (("tamp", _on(_B + "2", "wooden_cabinet_1_top_side", "collect the other bowl on the cabinet")),
            ("tamp", _on(_B + "1", _OTHER_ZONE, "move the left bowl to the free table zone")),
            ("expert", _on("popcorn_1", "kitchen_table_left_bowl_init_region", "put the popcorn where the bowl was"))),
           ("(On popcorn_1 kitchen_table_left_bowl_init_region)", "(On akita_black_bowl_2 wooden_cabinet_1_top_side)")),
)


# Outside TAMP's set in the same classes: it must refuse each before acting (zero steps).
LH_REFUSALS: tuple[LhCase, ...] = (
    LhCase("lh01_open_top_drawer", "lh01_drawer_bowls", (Subtask("open", TOP, None, "open the top drawer"),)),
    LhCase("lh03_bowl_onto_ramekin", "lh03_stack_ramekin",
           (_on(_B + "1", "glazed_rim_porcelain_ramekin_1", "stack the bowl onto the ramekin"),)),
    LhCase("lh03_cookies_on_cabinet", "lh03_stack_ramekin",
           (_on("cookies_1", "wooden_cabinet_1_top_side", "place the cookies on the cabinet"),)),
    LhCase("lh05_ketchup_on_plate", "lh05_drawer_ketchup",
           (_on("ketchup_1", "plate_1", "place the ketchup on the plate"),)),
    LhCase("lh06_ramekin_on_stove", "lh06_open_drawer_retrieve",
           (_on("glazed_rim_porcelain_ramekin_1", "flat_stove_1_cook_region", "place the ramekin on the stove"),)),
    LhCase("lh06_cookies_in_drawer", "lh06_open_drawer_retrieve",
           (_in("cookies_1", TOP, "place the cookies in the open drawer"),)),
    LhCase("lh07_turn_on_stove", "lh07_stove_bowl_wine",
           (Subtask("turn_on", "flat_stove_1", None, "turn on the stove"),)),
    LhCase("lh07_wine_on_rack", "lh07_stove_bowl_wine",
           (_on("wine_bottle_1", "wine_rack_1_top_region", "place the wine on the rack"),)),
    LhCase("lh10_popcorn_to_bowl_zone", "lh10_swap_bowl_popcorn",
           (_on("popcorn_1", "kitchen_table_left_bowl_init_region", "put the popcorn where the bowl was"),)),
)


def refusal_rows(seeds: range, cases: tuple[LhCase, ...] = LH_REFUSALS) -> list[dict[str, Any]]:
    """One row per out-of-set subtask: how often TAMP refused it before taking a step."""
    assert_dev_starts([(s, None) for s in seeds], "TAMP's card rows")

    rows = []
    for case, session in _sessions(cases):
        refused, reasons = 0, []
        t0 = time.monotonic()
        for seed in seeds:
            session.reset(seed=seed)
            r = run_policy(session, TampPolicy(), case.subtasks[0], case.max_steps, record=False)
            refused += r.failure_reason == "out_of_competence" and r.steps == 0
            if r.message not in reasons:
                reasons.append(r.message)
        n = len(seeds)
        rows.append({
            "policy": "tamp", "case": case.name, "skill": case.subtasks[0].skill,
            "condition": f"roboharness_lh/{case.task}", "competence": "outside",
            "successes": 0, "trials": n, "success_rate": 0.0, "refused_before_acting": refused,
            "median_steps": None, "failures": f"out_of_competence:{refused}" if refused else "-",
            "reason": reasons[0][:200] if reasons else "-", "wall_s": round(time.monotonic() - t0, 1),
        })
    return rows


def _sessions(cases: tuple[LhCase, ...]) -> Any:
    """(case, session) in order, one LIBERO env per class at a time (closed when the class changes)."""

    ensure_libero()

    tasks = {t.name: t for t in lh_tasks()}
    session, current = None, None
    try:
        for case in cases:
            if case.task != current:
                if session is not None:
                    session.close()
                session, current = create_session(tasks[case.task], seed=0), case.task
            yield case, session
    finally:
        if session is not None:
            session.close()


def _prepare(session: Any, case: LhCase, seed: int) -> str | None:
    """Do the case's earlier stages; None when all held, else why not."""

    for who, what in case.prepare:
        if who == "joints":
            set_joints(session, [what], np.random.default_rng(seed))
            continue
        if who == "fill":
            _fill(session, *what)
            continue
        policy = PrivilegedExpert(session) if who == "expert" else TampPolicy()
        what = what if who == "expert" else as_reported(session, what)  # the expert reads the simulator's names
        r = run_policy(session, policy, what, case.max_steps, record=False, finish_steps=60)
        if not r.success:
            return f"{who} {what.predicate}: {r.failure_reason}"
    return None


def _fill(session: Any, container: str, items: tuple[tuple[str, tuple[float, float, float]], ...]) -> None:
    """Scene set-up: set each item at its offset in ``container``'s frame, then let everything settle."""

    gt = session.ground_truth()
    model, data = gt["model"], gt["data"]
    body = model.body(f"{container}_main").id
    frame, origin = data.xmat[body].reshape(3, 3), data.xpos[body].copy()
    for name, offset in items:
        item = model.body(f"{name}_main").id
        joint = next(j for j in range(model.njnt) if model.jnt_bodyid[j] == item)
        adr = model.jnt_qposadr[joint]
        data.qpos[adr:adr + 3] = origin + frame @ np.asarray(offset, float)
        data.qvel[model.jnt_dofadr[joint]:model.jnt_dofadr[joint] + 6] = 0.0
    gt["sim"].forward()
    for _ in range(15):  # ~300 physics steps: they drop the few cm into it and come to rest
        session.step(HOLD_OPEN)


def as_reported(session: Any, st: Subtask) -> Subtask:
    """The subtask with a zone the cases name as the task file does (``kitchen_table_popcorn_init_region``)
    under the name the session reports it by (sim/regions.py), which is all TAMP's map knows."""
    names = session.region_aliases()
    return dataclasses.replace(st, obj=names.get(st.obj, st.obj),
                               target=names.get(st.target, st.target) if st.target else st.target)


def _policy(session: Any, case: LhCase) -> Any:
    """TAMP with the shipped table, plus the case's ``shape_types`` from their perceived shapes."""

    if not case.shape_types:
        return TampPolicy()
    seen = session.observe().perception
    added = {}
    for inst in case.shape_types:
        spec = type_from_shape(instance_type(inst), seen[inst].box, inst)
        spec.pop("learned_from", None)
        added[instance_type(inst)] = spec
    return TampPolicy(table=shipped_with({"objects": added}))


def run_case(session: Any, case: LhCase, seed: int) -> tuple[bool, str | None, int]:
    """One seed of one case: (success, failure note, TAMP steps)."""

    session.reset(seed=seed)
    why = _prepare(session, case, seed)
    if why is not None:
        return False, f"preparation_failed ({why})", 0
    steps = 0
    for st in case.subtasks:
        policy = _policy(session, case)
        r = run_policy(session, policy, as_reported(session, st), case.max_steps, record=False, finish_steps=60)
        steps += r.steps
        if not r.success:
            return False, f"{r.failure_reason}: {policy.failure_reason or r.message}"[:240], steps
    if case.stage_predicates:
        held = session.evaluate(list(case.stage_predicates))
        missing = [p.predicate for p in held if not p.satisfied]
        if missing:
            return False, "stage_predicate_false: " + ", ".join(missing), steps
    return True, None, steps


def lh_rows(seeds: range, cases: tuple[LhCase, ...] = LH_CASES,
            log: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """One row per case over ``seeds`` (LIBERO placement seeds of the class, dev only: the rows feed the
    card), one env per class."""
    assert_dev_starts([(s, None) for s in seeds], "TAMP's card rows")
    rows: list[dict[str, Any]] = []
    for case, session in _sessions(cases):
        ok, steps = 0, []
        fails: dict[str, int] = {}
        t0 = time.monotonic()
        notes: list[str] = []
        for seed in seeds:
            good, note, n = run_case(session, case, seed)
            ok += good
            if good:
                steps.append(n)
            else:
                key = (note or "?").split(":")[0].split(" (")[0]
                fails[key] = fails.get(key, 0) + 1
                notes.append(f"seed {seed}: {note}")
        n = len(seeds)
        rows.append({
            "policy": "tamp", "case": case.name, "skill": case.subtasks[-1].skill,
            "condition": f"roboharness_lh/{case.task}", "competence": "inside",
            "successes": ok, "trials": n, "success_rate": ok / n, "refused_before_acting": 0,
            "median_steps": float(np.median(steps)) if steps else None,
            "failures": ", ".join(f"{k}:{v}" for k, v in sorted(fails.items())) or "-",
            "reason": "; ".join(notes)[:300] or "-",
            "wall_s": round(time.monotonic() - t0, 1),
        })
        if log is not None:
            log(rows[-1])
    return rows


def card_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The policy card's ``historical_statistics.per_subtask`` rows for measured cases: one per kind of
    subtask (skill, object kind, target kind) in the roboharness_lh scene, summed over the cases that run
    one, each case counting with its own count (a case of two subtasks succeeds only when both do, so
    its count is a lower bound for each). Kinds, not tasks and instances: a row per class and instance
    would tell an agent reading the card which bowl of which class goes where."""
    by_name = {c.name: c for c in LH_CASES}
    out: dict[tuple[str, str, str | None], dict[str, Any]] = {}
    for row in rows:
        for st in by_name[row["case"]].subtasks:
            key = (st.skill, _kind(st.obj), _kind(st.target) if st.target else None)
            agg = out.setdefault(key, {"scene": "roboharness_lh", "skill": key[0], "object": key[1],
                                       "target": key[2], "attempts": 0, "successes": 0})
            agg["attempts"] += int(row["trials"])
            agg["successes"] += int(row["successes"])
    return list(out.values())


def _kind(name: str) -> str:
    """The kind a row names: a table zone (which the cases name as the task file does) is a zone of the
    kitchen table, like every zone a session reports (sim/regions.py); anything else its instance's kind."""
    return f"kitchen_table_{ZONE}" if name.startswith("kitchen_table_") else kind_of(name)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="TAMP on the roboharness_lh subtasks in its object set")
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--cases", default="", help="comma-separated case names (default: all)")
    p.add_argument("--refusals", action="store_true", help="the out-of-set refusal rows instead")
    p.add_argument("--card", metavar="ROWS.jsonl", help="print the TAMP card's per_subtask rows (YAML flow "
                   "lines) for the rows a previous run printed, instead of running anything")
    args = p.parse_args(argv)
    if args.card:
        with open(args.card) as f:
            measured = [json.loads(line) for line in f if line.strip()]
        for r in card_rows(measured):
            print("  - {" + ", ".join(f"{k}: {'null' if v is None else v}" for k, v in r.items()) + "}")
        return 0
    wanted = set(filter(None, args.cases.split(",")))
    if args.refusals:
        for row in refusal_rows(range(args.seeds)):
            print(json.dumps(row), flush=True)
        return 0
    cases = tuple(c for c in LH_CASES if not wanted or c.name in wanted)
    lh_rows(range(args.seeds), cases, log=lambda row: print(json.dumps(row), flush=True, file=sys.stdout))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
