"""Benchmark `evolution`: the episode-level learning curve of issue 8 (lab/eval/stream.py).

Three passes over a stream of ``roboharness_lh`` episodes (full: lh07 and lh09, seeds 0 and 1; quick:
two passes of lh07 seed 0, the evolving arm alone), run by the scripted agent through a real MCP client
session, from a deliberately bad setting (a mis-set TAMP grasp height for the bowl, cream cheese
withdrawn from the TAMP domain, the ramekin unfamiliar: in no shipped domain, but demonstrated in
memory; the wine bottle unfamiliar with nothing in memory to learn it from, only its perceived shape,
and laid in the rack, a fixture TAMP knows). Arms: well-configured reference (shipped configuration,
no evolution), evolution off, evolution on — same episodes, same seeds, each in a private
ROBOHARNESS_HOME.

The curve is the mean stage progress per pass (fraction of the class's stages whose BDDL predicates
hold after the episode, from the simulator). Every proposed update is reported with its exact
McNemar paired test on the agent's validation seeds and whether it was kept or rolled back.
"""

from __future__ import annotations

from typing import Any

from lab.eval.stream import BAD_GRASP, WITHDRAWN, run_stream, summarise_change
from lab.report import BenchReport

TARGET_GAP_POINTS = 5.0


def report_from(result: dict[str, Any]) -> BenchReport:
    """The benchmark's figures and rows from a ``run_stream`` result (no simulator here)."""
    curves = result["curves"]
    passes = result["passes"]
    rows: list[dict[str, Any]] = []
    for arm, r in result["arms"].items():
        for k in range(passes):
            kept = [c for c in r["changes"] if c["status"] == "kept" and _pass_of(r, c["id"]) == k + 1]
            rows.append({"arm": arm, "pass": k + 1, "progress": curves[arm]["progress"][k],
                         "success": curves[arm]["success"][k], "subtask_success": curves[arm]["subtask_success"][k],
                         "updates_kept": ", ".join(f"#{c['id']} {c['mechanism']} {c['target']}" for c in kept) or "—"})
    updates = {arm: [summarise_change(c) for c in r["changes"]] for arm, r in result["arms"].items()}
    lowered = [u for us in updates.values() for u in us
               if u["status"] == "kept" and u["before"] is not None and u["after"] < u["before"]]
    figures: dict[str, Any] = {
        "stream": result["stream"], "passes": passes,
        "bad_setting": {BAD_GRASP[0]: BAD_GRASP[1], "withdrawn_from_tamp_domain": list(WITHDRAWN),
                        "unfamiliar_demonstrated_in_memory": ["glazed_rim_porcelain_ramekin (lh09)"],
                        "unfamiliar_learnable_from_shape_only": ["wine_bottle (lh07)"]},
        "validation_seeds": result.get("validation_seeds"),
        "curves": curves, "progress_by_task": _by_task(result), "updates": updates,
        "declined": {a: r["declined"] for a, r in result["arms"].items()},
        "kept_updates_that_lowered_validated_success": len(lowered),
        "seeded_memory": result["seeded_memory"], "episodes": {a: r["episodes"] for a, r in result["arms"].items()},
        "seconds": result["seconds"], "target_gap_points": TARGET_GAP_POINTS,
    }
    if "reference" in curves and "on" in curves:
        gap = 100 * (curves["reference"]["progress"][-1] - curves["on"]["progress"][-1])
        figures["on_final_gap_to_reference_points"] = round(gap, 1)
        figures["target_met"] = gap <= TARGET_GAP_POINTS
    if "reference" in curves and "off" in curves:
        figures["off_final_gap_to_reference_points"] = round(
            100 * (curves["reference"]["progress"][-1] - curves["off"]["progress"][-1]), 1)
    return BenchReport("evolution", figures, rows, notes=[
        "curve: mean stage progress per pass (simulator's BDDL stage predicates, read after each episode)",
        "agent library: TAMP only (the bad settings are TAMP's; learned policies fail the lh layouts)",
        "paired test: exact McNemar on the agent's validation seeds; kept iff improved pairs >= worsened pairs "
        "(for parameters and grasps a tie only where some 'before' run failed)",
        "negative gap: evolution on ends above the shipped configuration (it learned a type the shipped one lacks)",
        "full episode success needs every stage; the stove knob (lh07) is outside TAMP"])


def _by_task(result: dict[str, Any]) -> dict[str, dict[str, list[float]]]:
    """Mean progress per pass for each task of the stream, per arm."""
    out: dict[str, dict[str, list[float]]] = {}
    for arm, r in result["arms"].items():
        tasks = sorted({e["task"] for e in r["episodes"]})
        out[arm] = {t: [round(sum(e["progress"] for e in eps) / len(eps), 4) if eps else 0.0
                        for eps in ([e for e in r["episodes"] if e["task"] == t and e["pass"] == k + 1]
                                    for k in range(result["passes"]))] for t in tasks}
    return out


def _pass_of(arm_result: dict[str, Any], change_id: int) -> int | None:
    for e in arm_result["episodes"]:
        if change_id in e["changes_in_episode"]:
            return int(e["pass"])
    return None


def run(quick: bool = False) -> BenchReport:
    # quick (lab/bench/quick.py): the evolving arm alone over two passes of lh07 seed 0, which runs every
    # mechanism (proposal, paired validation, keep or roll back); still minutes, as each unit is a
    # long-horizon episode and each proposal's validation episodes
    if quick:
        return report_from(run_stream(quick=True, arms=("on",), passes=2))
    return report_from(run_stream())
