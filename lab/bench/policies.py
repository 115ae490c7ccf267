"""Capability benchmark of the policies (first version: the privileged expert per skill).

``roboharness bench policies [--quick]`` runs each skill case from LIBERO's fixed initial states
0..n-1 of the libero_goal scene (all libero_goal tasks share one scene, so one env serves every
case) and reports the success rate and step counts. A case may have preparation subtasks (e.g.
"close" starts from a drawer the expert opened first); only the measured subtask counts, and a
seed whose preparation fails is counted as a failure of the case, not skipped.

The TAMP / learned-policy matrix (policy x skill x start x perturbation) extends this module.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from lab.bench.quick import QUICK_STARTS, pick
from lab.bench.tamp_lh import LH_CASES, LH_REFUSALS, lh_rows, refusal_rows
from lab.expert.expert import PrivilegedExpert
from lab.report import BenchReport
from policies.runner import run_policy
from sim.libero_setup import ensure_libero
from sim.session import create_session
from sim.subtasks import Subtask
from sim.suites import get_task

SCENE_TASK = ("libero_goal", "put_the_bowl_on_the_plate")


@dataclass(frozen=True)
class SkillCase:
    name: str
    subtask: Subtask
    prepare: tuple[Subtask, ...] = ()
    max_steps: int = 500


BOWL = "akita_black_bowl_1"
EXPERT_CASES: tuple[SkillCase, ...] = (
    SkillCase("bowl_on_plate", Subtask("pick_place_on", BOWL, "plate_1", "put the bowl on the plate")),
    SkillCase("bowl_on_stove", Subtask("pick_place_on", BOWL, "flat_stove_1_cook_region", "put the bowl on the stove")),
    SkillCase("bowl_on_cabinet", Subtask("pick_place_on", BOWL, "wooden_cabinet_1_top_side",
                                         "put the bowl on top of the cabinet")),
    SkillCase("cream_cheese_in_bowl", Subtask("pick_place_on", "cream_cheese_1", BOWL,
                                              "put the cream cheese in the bowl")),
    SkillCase("open_middle_drawer", Subtask("open", "wooden_cabinet_1_middle_region", None,
                                            "open the middle drawer of the cabinet")),
    SkillCase("open_top_drawer", Subtask("open", "wooden_cabinet_1_top_region", None, "open the top drawer")),
    SkillCase("close_top_drawer", Subtask("close", "wooden_cabinet_1_top_region", None, "close the top drawer"),
              prepare=(Subtask("open", "wooden_cabinet_1_top_region"),)),
    SkillCase("turn_on_stove", Subtask("turn_on", "flat_stove_1", None, "turn on the stove")),
    SkillCase("turn_off_stove", Subtask("turn_off", "flat_stove_1", None, "turn off the stove"),
              prepare=(Subtask("turn_on", "flat_stove_1"),)),
    SkillCase("bowl_in_open_top_drawer", Subtask("pick_place_in", BOWL, "wooden_cabinet_1_top_region",
                                                 "put the bowl in the top drawer"),
              prepare=(Subtask("open", "wooden_cabinet_1_top_region"),)),
    SkillCase("wine_bottle_on_cabinet", Subtask("pick_place_on", "wine_bottle_1", "wooden_cabinet_1_top_side",
                                                "put the wine bottle on top of the cabinet")),
)

QUICK_EXPERT = ("bowl_on_plate", "open_top_drawer", "close_top_drawer")
QUICK_LH = ("lh07_s1_bowl_on_stove",)
QUICK_REFUSALS = ("lh07_turn_on_stove",)


def expert_rows(session: Any, seeds: range, cases: tuple[SkillCase, ...] = EXPERT_CASES,
                log: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """One row per case: successes over ``seeds`` (LIBERO initial-state indices) of the expert.
    ``log`` gets each row as soon as its case is done (long sweeps on a shared machine)."""

    rows = []
    for case in cases:
        ok, steps = 0, []
        reasons: dict[str, int] = {}
        t0 = time.monotonic()
        for seed in seeds:
            session.reset(seed=seed, init_state=seed)
            prepared = True
            for prep in case.prepare:
                r = run_policy(session, PrivilegedExpert(session), prep, case.max_steps, record=False,
                               stop_on_success=False)
                prepared = prepared and r.success
            if not prepared:
                reasons["preparation_failed"] = reasons.get("preparation_failed", 0) + 1
                continue
            r = run_policy(session, PrivilegedExpert(session), case.subtask, case.max_steps, record=False)
            ok += r.success
            if r.success:
                steps.append(r.steps)
            else:
                reasons[r.failure_reason or "?"] = reasons.get(r.failure_reason or "?", 0) + 1
        n = len(seeds)
        rows.append({"policy": "privileged_expert", "case": case.name, "skill": case.subtask.skill,
                     "successes": ok, "trials": n, "success_rate": ok / n,
                     "median_steps": float(np.median(steps)) if steps else None,
                     "failures": ", ".join(f"{k}:{v}" for k, v in sorted(reasons.items())) or "-",
                     "wall_s": round(time.monotonic() - t0, 1)})
        if log is not None:
            log(rows[-1])
    return rows


def row_seeds(quick: bool) -> range:
    """The LIBERO initial states (used as seeds too) the libero_goal rows are measured on: dev, as the
    rows feed the TAMP card and routing."""
    return QUICK_STARTS if quick else range(10)


def scene_rows(row_fn: Callable[..., list[dict[str, Any]]], quick: bool,
               **kwargs: Any) -> tuple[list[dict[str, Any]], range]:
    """Rows of a capability benchmark, computed in one libero_goal session (LIBERO initial states as seeds)."""

    ensure_libero()

    seeds = row_seeds(quick)
    session = create_session(get_task(*SCENE_TASK), seed=0, init_state=0)
    try:
        return row_fn(session, seeds, **kwargs), seeds
    finally:
        session.close()


def lh_row_seeds(quick: bool) -> range:
    """The roboharness_lh placement seeds TAMP's lh rows are measured on (dev: they feed its card)."""
    return QUICK_STARTS if quick else range(10)


def run(quick: bool = False) -> BenchReport:

    def log(row: dict[str, Any]) -> None:
        print(json.dumps(row), file=sys.stderr, flush=True)

    # quick (lab/bench/quick.py): a pick-and-place, an articulated skill and one with a preparation;
    # one TAMP stage of the lh scene and one refusal in the same class
    expert_cases = pick(EXPERT_CASES, QUICK_EXPERT) if quick else EXPERT_CASES
    rows, seeds = scene_rows(expert_rows, quick, cases=expert_cases, log=log)
    single = [r for r in rows if not r["case"].startswith(("bowl_in_open", "wine"))]
    # TAMP on the roboharness_lh stages in its object set (lab/bench/tamp_lh.py)
    lh_seeds = lh_row_seeds(quick)
    tamp_lh = lh_rows(lh_seeds, pick(LH_CASES, QUICK_LH) if quick else LH_CASES, log=log)
    refusals = refusal_rows(lh_seeds, pick(LH_REFUSALS, QUICK_REFUSALS) if quick else LH_REFUSALS)
    figures = {
        "expert_seeds_per_case": len(seeds),
        "expert_success_by_case": {r["case"]: r["success_rate"] for r in rows},
        "expert_mean_success_single_skills": float(np.mean([r["success_rate"] for r in single])),
        "tamp_lh_seeds_per_case": len(lh_seeds),
        "tamp_lh_success_by_case": {r["case"]: r["success_rate"] for r in tamp_lh},
        "tamp_lh_cases_at_or_above_0.8": sum(r["success_rate"] >= 0.8 for r in tamp_lh),
        "tamp_lh_cases": len(tamp_lh),
        "tamp_lh_refused_before_acting": sum(r["refused_before_acting"] for r in refusals),
        "tamp_lh_refusal_trials": sum(r["trials"] for r in refusals),
    }
    rows = rows + tamp_lh + refusals
    notes = [
        "privileged expert = ground-truth scripted controller used only for demonstrations; not an agent policy",
        f"scene: {SCENE_TASK[0]}/{SCENE_TASK[1]} (all libero_goal tasks share it); seeds = LIBERO initial states "
        f"0..{len(seeds) - 1}",
        "close/turn_off/bowl_in_open_top_drawer start after the expert's own open/turn_on/open; a failed "
        "preparation counts as a failure",
        "tamp rows: roboharness_lh stages in TAMP's object set, seeds = the class's LIBERO placement seeds; "
        "earlier in-set stages by TAMP itself, an open drawer written into its joint, the stove knob and the "
        "popcorn by the privileged expert (scene set-up); a failed set-up counts as a failure",
    ]
    return BenchReport("policies", figures, rows, notes)
