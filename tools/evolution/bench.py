"""Benchmark `evolution`: a learning curve from a deliberately bad setting, evolution on vs off.

The mis-set knob is TAMP's grasp height for the black bowl (tamp.grasp_z_offset.akita_black_bowl,
raised above the rim, so grasps close on air). A stream of passes runs TAMP on libero_goal's
"put the bowl on the plate" over fresh seeds. With evolution on, persistent failure in a pass
triggers SIMPACT-like grasp adaptation (one grid step down), each step validated on that pass's
seeds with the exact McNemar paired test and kept only if success does not drop. Off, nothing
changes. The well-configured reference is the shipped setting on the same seeds. This is a
subtask-level curve; the issue's episode-level curve over roboharness_lh is not run here.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

from core.bench import BenchReport

TASK = ("libero_goal", "put_the_bowl_on_the_plate")
KNOB = "tamp.grasp_z_offset.akita_black_bowl"


def run(quick: bool = False) -> BenchReport:
    home = Path(tempfile.mkdtemp(prefix="rh-evolution-bench-"))
    os.environ["ROBOHARNESS_HOME"] = str(home)  # a private params/overlay/log: the user's are untouched
    from core.params import open_default_params
    from policies.cards import CardRepository
    from policies.registry import load_policy
    from policies.runner import run_policy
    from sim.session import create_session
    from sim.subtasks import Subtask
    from sim.suites import get_task
    from tools.evolution.manager import EvolutionManager, Stores
    from tools.evolution.paired import ValidationSet
    from tools.evolution.rules import RuleStore
    from tools.evolution.tamp_overlay import open_overlay

    bad = 0.02 if quick else 0.03  # both close the hand above the rim (probed: 0.01 still grasps)
    n = 2 if quick else 6
    passes = 2 if quick else 3
    subtask = Subtask("pick_place_on", "akita_black_bowl_1", "plate_1", "put the black bowl on the plate")
    params = open_default_params()
    manager = EvolutionManager(Stores(params, RuleStore(), open_overlay(), CardRepository(evolved_dir=home / "cards")))
    session = create_session(get_task(*TASK), seed=0)
    t0 = time.perf_counter()

    def episode_pass(seeds: list[int]) -> list[bool]:
        out = []
        for s in seeds:
            session.reset(seed=s)
            out.append(run_policy(session, load_policy("tamp"), subtask, 300, record=False).success)
        return out

    rows: list[dict[str, Any]] = []
    updates: list[dict[str, Any]] = []
    try:
        curves: dict[str, list[float]] = {}
        for mode in ("reference", "off", "on"):
            params.set(KNOB, 0.0 if mode == "reference" else bad, f"{mode}: start of the stream")
            curves[mode] = []
            for k in range(passes):
                seeds = [1000 + k * n + i for i in range(n)]
                outcomes = episode_pass(seeds)
                rate = sum(outcomes) / n
                curves[mode].append(rate)
                row = {"mode": mode, "pass": k + 1, "success": rate, KNOB: params.get(KNOB), "updates": ""}
                if mode == "on" and n - sum(outcomes) >= max(2, n // 2):  # persistent: most of the pass failed
                    vs = ValidationSet(*TASK, "tamp", subtask, tuple(seeds), 300)
                    for _ in range(8):
                        entry = manager.adapt_grasp("akita_black_bowl", "z", "decrease",
                                                    f"pass {k + 1}: {n - sum(outcomes)}/{n} grasps failed", vs)
                        v = entry["validation"]
                        updates.append({"pass": k + 1, "status": entry["status"], "to": entry["change"].get("to"),
                                        "before": v["success_before"], "after": v["success_after"],
                                        "p_value": round(v["p_value"], 4)})
                        if entry["status"] != "kept" or v["success_after"] == 1.0:
                            break
                    row["updates"] = ", ".join(f"{u['status']}→{u['to']}" for u in updates if u["pass"] == k + 1)
                rows.append(row)
    finally:
        session.close()
    worsened = [u for u in updates if u["status"] == "kept" and u["after"] < u["before"]]
    figures = {
        "passes": passes, "seeds_per_pass": n, "bad_setting": bad,
        "reference": curves["reference"], "evolution_off": curves["off"], "evolution_on": curves["on"],
        "on_final_gap_to_reference_points": round(100 * (curves["reference"][-1] - curves["on"][-1]), 1),
        "target_gap_points": 5.0, "updates": updates, "kept_updates_that_lowered_success": len(worsened),
        "seconds": round(time.perf_counter() - t0, 1),
    }
    return BenchReport("evolution", figures, rows, notes=[
        "paired test: exact McNemar on the pass's seeds; kept iff improved pairs >= worsened pairs",
        "subtask-level stream (TAMP bowl→plate, libero_goal); the roboharness_lh episode curve is not run"])
