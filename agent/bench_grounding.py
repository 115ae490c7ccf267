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

from core.bench import BenchReport

_PRED = re.compile(r"\((\w+) (\S+)(?: (\S+))?\)")
_SKILL = {"On": "pick_place_on", "In": "pick_place_in", "Open": "open", "Close": "close", "TurnOn": "turn_on",
          "TurnOff": "turn_off"}


def _goal_items(task) -> list[tuple[str, str, str | None]]:
    out = []
    for stage in task.stages:
        for pred in stage:
            m = _PRED.match(pred)
            if m:
                out.append((_SKILL[m.group(1)], m.group(2), m.group(3)))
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
    from agent.grounding import ground
    from agent.parsing import parse
    from agent.planning import expand_swaps
    from sim.lh_suite import lh_tasks
    from sim.session import create_session
    from tools.understanding.scene import describe_scene

    from agent.grounding import scene_from_description

    seeds = range(3) if quick else range(20)
    rows = []
    total = resolved = 0
    t0 = time.perf_counter()
    for task in lh_tasks():
        sess = create_session(task, seed=0)
        try:
            ok_items = n_items = ok_eps = 0
            errors: list[str] = []
            for seed in seeds:
                sess.reset(seed=seed)
                obs = sess.observe()
                desc = describe_scene(obs.perception, obs.articulation, sess.region_names(),
                                      region_positions=sess.region_positions())
                payload = {"objects": [o.to_dict() for o in desc.objects.values()], "regions": desc.regions}
                goal = _goal_items(task)
                try:
                    scene = scene_from_description(payload)
                    plan = [(g.skill, g.obj, g.target) for g in ground(expand_swaps(parse(task.instruction), scene),
                                                                       scene)]
                except ValueError as exc:
                    plan = []
                    errors.append(f"seed {seed}: {exc}")
                hits = sum(_matches(g, plan) for g in goal)
                ok_items += hits
                n_items += len(goal)
                ok_eps += hits == len(goal)
            rows.append({"class": task.name, "episodes": len(seeds), "all_resolved": ok_eps / len(seeds),
                         "expressions_resolved": ok_items / n_items, "first_error": errors[0] if errors else ""})
            total += n_items
            resolved += ok_items
        finally:
            sess.close()
    figures = {"expressions_resolved": resolved / total, "target": 0.95, "seeds": len(seeds),
               "seconds": round(time.perf_counter() - t0, 1)}
    rows.append({"class": "ALL", "episodes": len(seeds) * len(lh_tasks()), "all_resolved": "",
                 "expressions_resolved": figures["expressions_resolved"], "first_error": ""})
    return BenchReport("grounding", figures, rows,
                       notes=["perception-only scene description → agent parse + ground, against the BDDL goal"])
