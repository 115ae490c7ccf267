"""The TAMP policy's rows of the policies benchmark: success inside its competence, refusals outside.

    tamp_rows(session, seeds)         -> row dicts (same shape as lab.bench.policies.expert_rows)
    run(quick=False)                  -> a BenchReport of the TAMP rows alone
    python -m lab.bench.tamp [--quick]

Inside its competence (known objects, pick-and-place; pushing a drawer shut) a row counts goal-predicate successes over
LIBERO initial states; outside it (opening, knobs, an unknown object, a closed drawer) a row
counts how often the policy refused *before acting* (out_of_competence, zero steps) and quotes its
reason. Some cases need a prepared scene (an open drawer): the privileged expert prepares it, as a
test fixture would; only the TAMP subtask counts. Conditions add the session's perturbations (pose
noise of perception, a perturbed robot start) to the known-object cases.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.split import assert_dev_starts
from lab.bench.policies import scene_rows
from lab.bench.quick import pick
from lab.expert.expert import PrivilegedExpert
from lab.report import BenchReport, write_report
from policies.runner import run_policy
from policies.tamp import TampPolicy
from sim.subtasks import Subtask
from sim.types import Perturbation

SCENE_TASK = ("libero_goal", "put_the_bowl_on_the_plate")  # every libero_goal task shares this scene
BOWL = "akita_black_bowl_1"
TOP = "wooden_cabinet_1_top_region"
MIDDLE = "wooden_cabinet_1_middle_region"


@dataclass(frozen=True)
class TampCase:
    name: str
    subtask: Subtask
    in_competence: bool
    prepare: tuple[Subtask, ...] = ()
    perturbation: Perturbation | None = None
    max_steps: int = 500

    @property
    def condition(self) -> str:
        p = self.perturbation
        return "default" if p is None else f"{p.category}@{p.severity:g}"


def _on(obj: str, target: str, text: str) -> Subtask:
    return Subtask("pick_place_on", obj, target, text)


PLATE = _on(BOWL, "plate_1", "put the bowl on the plate")
TAMP_CASES: tuple[TampCase, ...] = (
    TampCase("bowl_on_plate", PLATE, True),
    TampCase("bowl_on_stove", _on(BOWL, "flat_stove_1_cook_region", "put the bowl on the stove"), True),
    TampCase("bowl_on_cabinet", _on(BOWL, "wooden_cabinet_1_top_side", "put the bowl on top of the cabinet"), True),
    TampCase("cream_cheese_in_bowl", _on("cream_cheese_1", BOWL, "put the cream cheese in the bowl"), True),
    TampCase("bowl_in_open_top_drawer", Subtask("pick_place_in", BOWL, TOP, "put the bowl in the top drawer"),
             True, prepare=(Subtask("open", TOP),)),
    TampCase("bowl_on_plate", PLATE, True, perturbation=Perturbation("sensor_noise", 0.5)),
    TampCase("bowl_on_plate", PLATE, True, perturbation=Perturbation("robot_init", 0.5)),
    TampCase("close_top_drawer", Subtask("close", TOP, None, "close the top drawer"), True,
             prepare=(Subtask("open", TOP),)),
    TampCase("close_middle_drawer", Subtask("close", MIDDLE, None, "close the middle drawer"), True,
             prepare=(Subtask("open", MIDDLE),)),
    # Outside its competence: it must refuse before acting.
    TampCase("open_middle_drawer", Subtask("open", MIDDLE, None, "open the middle drawer"), False),
    TampCase("turn_on_stove", Subtask("turn_on", "flat_stove_1", None, "turn on the stove"), False),
    TampCase("wine_bottle_on_cabinet", _on("wine_bottle_1", "wooden_cabinet_1_top_side",
                                           "put the wine bottle on top of the cabinet"), False),
    TampCase("bowl_in_closed_top_drawer", Subtask("pick_place_in", BOWL, TOP, "put the bowl in the top drawer"),
             False),
)


QUICK_CASES = (("bowl_on_plate", "default"), ("bowl_on_plate", "sensor_noise@0.5"), ("open_middle_drawer", "default"))


def tamp_rows(session: Any, seeds: range, cases: tuple[TampCase, ...] = TAMP_CASES) -> list[dict[str, Any]]:
    """One row per case over ``seeds`` (LIBERO initial-state indices, dev only: the rows feed the card)
    in one shared session."""
    assert_dev_starts([(s, s) for s in seeds], "TAMP's card rows")

    rows = []
    for case in cases:
        ok, refused = 0, 0
        steps: list[int] = []
        reasons: dict[str, int] = {}
        messages: list[str] = []
        t0 = time.monotonic()
        session.set_perturbation(case.perturbation)
        for seed in seeds:
            session.reset(seed=seed, init_state=seed)
            prepared = True
            for prep in case.prepare:  # scene set-up only (not part of the measured TAMP run)
                r = run_policy(session, PrivilegedExpert(session), prep, case.max_steps, record=False,
                               stop_on_success=False)
                prepared = prepared and r.success
            if not prepared:
                reasons["preparation_failed"] = reasons.get("preparation_failed", 0) + 1
                continue
            r = run_policy(session, TampPolicy(), case.subtask, case.max_steps, record=False)
            ok += r.success
            if r.failure_reason == "out_of_competence" and r.steps == 0:
                refused += 1
                if r.message not in messages:
                    messages.append(r.message)
            if r.success:
                steps.append(r.steps)
            else:
                reasons[r.failure_reason or "?"] = reasons.get(r.failure_reason or "?", 0) + 1
        session.set_perturbation(None)
        n = len(seeds)
        rows.append({
            "policy": "tamp", "case": case.name, "skill": case.subtask.skill, "condition": case.condition,
            "competence": "inside" if case.in_competence else "outside",
            "successes": ok, "trials": n, "success_rate": ok / n, "refused_before_acting": refused,
            "median_steps": float(np.median(steps)) if steps else None,
            "failures": ", ".join(f"{k}:{v}" for k, v in sorted(reasons.items())) or "-",
            "reason": messages[0][:200] if messages else "-",
            "wall_s": round(time.monotonic() - t0, 1),
        })
    return rows


def run(quick: bool = False) -> BenchReport:

    # quick (lab/bench/quick.py): a pick-and-place inside its competence, the same under pose noise, and
    # a refusal of an articulated skill
    cases = pick(TAMP_CASES, QUICK_CASES, key=lambda c: (c.name, c.condition)) if quick else TAMP_CASES
    rows, seeds = scene_rows(tamp_rows, quick, cases=cases)
    inside = [r for r in rows if r["competence"] == "inside" and r["condition"] == "default"]
    outside = [r for r in rows if r["competence"] == "outside"]
    figures = {
        "tamp_seeds_per_case": len(seeds),
        "tamp_success_by_case": {f"{r['case']}[{r['condition']}]": r["success_rate"] for r in rows},
        "tamp_mean_success_inside_default": float(np.mean([r["success_rate"] for r in inside])),
        "tamp_refusal_rate_outside": float(np.mean([r["refused_before_acting"] / r["trials"] for r in outside])),
    }
    notes = [
        f"scene {SCENE_TASK[0]}/{SCENE_TASK[1]}; seeds = LIBERO initial states 0..{len(seeds) - 1}; "
        "success = the subtask's BDDL predicate (simulator's check)",
        "TAMP plans from perception (session pose noise included), never from ground truth; "
        "'prepare' subtasks (opening a drawer) are done by the privileged expert as scene set-up only",
    ]
    return BenchReport("tamp", figures, rows, notes)


def main(argv: list[str] | None = None) -> int:

    p = argparse.ArgumentParser(description="TAMP rows of the policies benchmark")
    p.add_argument("--quick", action="store_true")
    args = p.parse_args(argv)
    report = run(quick=args.quick)
    path = write_report(report, quick=args.quick)
    print(report.table())
    print(f"\nfigures: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
