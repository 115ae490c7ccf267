"""The capability matrix's report: the table's columns, who is competent where (>= COMPETENT on the
default start, nominal), and what the full matrix would cost at the measured speed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lab.capability.plan import NOMINAL, SEED0, Plan
from lab.dev_starts import MEASURE_STATES
from lab.report import BenchReport

COLUMNS = ("policy", "skill_type", "start", "perturbation", "successes", "trials", "success_rate", "ci95_lo",
           "ci95_hi", "refused_before_acting", "unavailable", "prior_no_motion", "median_steps", "failures")
COMPETENT = 0.8


def summarise(rows: list[dict[str, Any]], plan: Plan, measured_now: int, wall_s: float) -> dict[str, Any]:
    """Figures: default-start nominal success per policy and skill type, who covers what, and what the
    full matrix would cost at the measured seconds per episode."""
    base = {(r["policy"], r["skill_type"]): r for r in rows if r["start"] == "default" and r["perturbation"] == NOMINAL}
    by_policy: dict[str, dict[str, float | None]] = {}
    for (p, s), r in sorted(base.items()):
        by_policy.setdefault(p, {})[s] = r["success_rate"]
    competent = {p: sorted(s for s, v in d.items() if v is not None and v >= COMPETENT) for p, d in by_policy.items()}
    types = sorted({r["skill_type"] for r in rows})
    seeds_run = sum(int(r["seeds_asked"]) for r in rows)
    per_seed = sum(float(r["wall_s"]) for r in rows) / seeds_run if seeds_run else None
    full = type(plan)(plan.policies)  # the whole matrix for these policies
    full_episodes = full.size() * full.seeds
    return {
        "cells": len(rows), "cells_measured_now": measured_now, "cells_from_jsonl": len(rows) - measured_now,
        "episodes_asked": seeds_run, "wall_s": round(wall_s, 1),
        "seconds_per_episode": round(per_seed, 2) if per_seed is not None else None,
        "success_default_nominal": by_policy,
        f"competent_skill_types_ge_{COMPETENT}": competent,
        "single_policy_covering_every_skill_type": [p for p, c in competent.items() if set(types) <= set(c)],
        "full_matrix_cells": full.size(), "full_matrix_episodes": full_episodes,
        "full_matrix_estimate_hours": round(full_episodes * per_seed / 3600, 1) if per_seed is not None else None,
    }


def report(rows: list[dict[str, Any]], plan: Plan, measured_now: int, wall_s: float, name: str,
           done_path: Path) -> BenchReport:
    figures = summarise(rows, plan, measured_now, wall_s)
    figures["plan"] = {"policies": list(plan.policies), "cases": [c.case for c in plan.cells],
                       "starts": (list(plan.starts) if plan.starts is not None
                                  else "default + after:<each other policy>"),
                       "perturbations": list(plan.perturbations), "seeds": plan.seeds, "severity": plan.severity}
    figures["cells_detail"] = rows
    table = [{k: r.get(k) for k in COLUMNS} for r in rows]
    notes = [
        "scene libero_goal (one env); success = the subtask's BDDL predicate checked by the simulator after "
        "every step; intervals: Wilson 95% (core.stats)",
        f"seeds (dev split): episode seed {SEED0}+i, LIBERO initial state {max(MEASURE_STATES)}-(i mod "
        f"{len(MEASURE_STATES)}) (held out from the BC demos); "
        f"perturbations at severity {plan.severity:g}; language = the instruction paraphrased",
        "close / turn_off start after the privileged expert opened the drawer / turned the stove on (set-up only); "
        "after:<Q> = Q first ran the preceding subtask (open the middle drawer before a pick-and-place, bowl on "
        "the plate before an articulated skill); seeds where Q never moved are not counted (prior_no_motion)",
        f"finished cells: {done_path} (a rerun skips them; a changed policy gets new cells)",
        f"full matrix: {figures['full_matrix_cells']} cells, {figures['full_matrix_episodes']} episodes, "
        f"about {figures['full_matrix_estimate_hours']} h at {figures['seconds_per_episode']} s per episode "
        "(measured in this run)",
    ]
    out = BenchReport(name, figures, table, notes)
    return out
