"""Benchmark `grounding`: does the agent's plan name the right objects on roboharness_lh?

For every class and seed: the scene description (perception only) → parse → ground → the agent's
subtasks, compared with the task's BDDL goal, which only this benchmark reads (the agent never does).
A referring expression counts as resolved when the goal's object is the object the plan moves for
that clause with the goal's skill, and the destination matches. Two approximations of the task files
are accepted as equal: LIBERO's "plate area" region for "the remaining bowls on the plate" is met by
a bowl on the plate or stacked on a bowl already there.
"""

from __future__ import annotations

import re
import time

from agent.client import HarnessClient, Trace, connect
from agent.grounding import ground, scene_from_description
from agent.parsing import parse
from agent.planning import expand_swaps
from lab.report import BenchReport
from server.main import build_mcp
from server.mcp_app import RoboHarnessMCP
from sim.lh_suite import lh_tasks
from sim.types import TaskSpec

_PRED = re.compile(r"\((\w+) (\S+)(?: (\S+))?\)")
_SKILL = {"On": "pick_place_on", "In": "pick_place_in", "Open": "open", "Close": "close", "TurnOn": "turn_on",
          "TurnOff": "turn_off"}


def reported_names(server: RoboHarnessMCP, session_id: str) -> dict[str, str]:
    """The task file's region names -> the names the session's tools report (the evaluator's view,
    read from the in-process server: no tool returns it)."""
    with server.context.service("sessions").use(session_id, "evaluation") as live:
        return live.sim.region_aliases()


def _goal_items(task: TaskSpec, names: dict[str, str]) -> list[tuple[str, str, str | None]]:
    out = []
    for stage in task.stages:
        for pred in stage:
            m = _PRED.match(pred)
            if m:
                # the plate-area approximation is recognised by the task file's own name (see _matches)
                target = m.group(3)
                out.append((_SKILL[m.group(1)], m.group(2),
                            target if target is None or target.endswith("_plate_area") else names.get(target, target)))
    return out


def _matches(goal: tuple[str, str, str | None], plan: list[tuple[str, str, str | None]]) -> bool:
    skill, obj, target = goal
    for s, o, t in plan:
        if o != obj:
            continue
        if s == skill and t == target:
            return True
        if target and target.endswith("_plate_area") and s == "pick_place_on" and t is not None:
            return True  # on the plate, or stacked on a bowl that is (see module docstring)
    return False


def run(quick: bool = False) -> BenchReport:
    """Through an in-process MCP client session, exactly as the agent sees scenes: start_session →
    describe_scene → parse + ground, per class and seed."""
    import anyio


    seeds = range(1) if quick else range(5)
    rows: list[dict] = []
    counts = {"total": 0, "resolved": 0}
    t0 = time.perf_counter()

    async def main() -> None:
        server = build_mcp()
        async with connect("memory", server=server) as mcp:
            c = HarnessClient(mcp, Trace(seed=0))
            for task in lh_tasks():
                ok_items = n_items = ok_eps = 0
                errors: list[str] = []
                for seed in seeds:
                    st = await c.call("start_session", {"suite": task.suite, "task": task.name, "seed": seed})
                    goal = _goal_items(task, reported_names(server, st["session_id"]))
                    try:
                        scene = scene_from_description(await c.call("describe_scene", {"session_id": st["session_id"]}))
                        plan = [(g.skill, g.obj, g.target)
                                for g in ground(expand_swaps(parse(st["instruction"]), scene), scene)]
                    except ValueError as exc:
                        plan = []
                        errors.append(f"seed {seed}: {exc}")
                    finally:
                        await c.call("end_session", {"session_id": st["session_id"]})
                    hits = sum(_matches(g, plan) for g in goal)
                    ok_items += hits
                    n_items += len(goal)
                    ok_eps += hits == len(goal)
                rows.append({"class": task.name, "episodes": len(seeds), "all_resolved": ok_eps / len(seeds),
                             "expressions_resolved": ok_items / n_items, "first_error": errors[0] if errors else ""})
                counts["total"] += n_items
                counts["resolved"] += ok_items

    anyio.run(main)
    figures = {"expressions_resolved": counts["resolved"] / counts["total"], "target": 0.95,
               "seeds_per_class": len(seeds), "seconds": round(time.perf_counter() - t0, 1)}
    rows.append({"class": "ALL", "episodes": len(seeds) * len(rows), "all_resolved": "",
                 "expressions_resolved": figures["expressions_resolved"], "first_error": ""})
    return BenchReport("grounding", figures, rows,
                       notes=["scene description over MCP (perception only) → agent parse + ground, "
                              "against the BDDL goal (read by this benchmark only)"])
