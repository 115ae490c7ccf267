"""Benchmark `language`: does the agent's plan of every LIBERO and roboharness_lh instruction reach the
task's goal, and does a human paraphrase give the same plan or a clear refusal?

For each of the 140 tasks (LIBERO's five suites and roboharness_lh): the scene description of its first
dev start, as the agent gets it over MCP (lab/bench/scene_cache.py) → parse → ground → the grounded
plan. The plan is then played out over the perceived initial state (what each object rests on or in,
the parts' states): each pick-and-place puts its object on or in its target, carrying what stands on
it; each open/close/turn changes the part. The task counts as right when every predicate of its BDDL
goal holds at the end — the benchmark reads the goal, the agent never does. An On(object, table zone)
holds when the object ends inside the zone's ranges (the BDDL file's, about the zone's centre), so
"the remaining bowls on the plate" is met by a bowl on the plate or stacked on one that is.

Each hand-written paraphrase (sim/human_paraphrases.yaml) is planned in its task's scene and counts as
*same* (the played-out end state equals the original's), *refused* (a ParseError naming the word and
the clause, or a GroundingError naming the phrase) or *wrong* (any other plan). The ``test`` half is
reported only; nothing is tuned on it.

``--quick`` plans all of them in the scene descriptions committed with the benchmark
(``lab/bench/data/language_scenes.json.gz``, written by ``python -m lab.bench.language --snapshot``
from a current cache) and plans one task in a live scene, checking the snapshot still gives its plan.
"""

from __future__ import annotations

import argparse
import gzip
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agent.grounding import GroundingError, ground, scene_from_description
from agent.parsing import ParseError, parse
from agent.planning import expand_swaps
from lab.bench.scene_cache import SUITES, all_tasks, describe_tasks, fingerprint
from lab.report import BenchReport
from sim.human_paraphrases import paraphrases
from sim.libero_setup import ensure_libero
from sim.regions import public_names
from sim.types import TaskSpec

SNAPSHOT = Path(__file__).parent / "data" / "language_scenes.json.gz"
LIVE_CHECK = ("libero_spatial", "pick_up_the_black_bowl_between_the_plate_and_the_ramekin_and_place_it_on_the_plate")
Plan = list[tuple[str, str, str | None]]


# ----- the task's goal (read by this benchmark only) ------------------------------------------------------
@dataclass(frozen=True)
class Goal:
    predicates: tuple[tuple[str, ...], ...]  # ("on", obj, target), ("open", part) … lower-case, as in BDDL
    zones: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)  # table zone -> ranges
    table: str = ""  # the workspace the zones are on
    public: dict[str, str] = field(default_factory=dict)  # the task file's zone name -> the name tools show


def goal_of(task: TaskSpec) -> Goal:
    ensure_libero()
    from libero.libero.envs.bddl_utils import robosuite_parse_problem

    problem = robosuite_parse_problem(task.bddl_path)
    preds = tuple(tuple(str(a) for a in p) for p in problem["goal_state"])
    tables = {name for cat, names in problem["fixtures"].items() if cat.endswith("table") for name in names}
    zones = {name: tuple(float(v) for v in r["ranges"][0]) for name, r in problem["regions"].items()
             if r["target"] in tables and r.get("ranges")}
    return Goal(preds, zones, next(iter(tables), ""), public_names(problem["regions"]))  # type: ignore[arg-type]


# ----- playing a plan out over the perceived initial state ---------------------------------------------
@dataclass
class EndState:
    support: dict[str, str]  # object -> what it rests on or in
    parts: dict[str, str]  # part or fixture -> open / closed / on / off

    def key(self) -> tuple:
        return tuple(sorted(self.support.items())), tuple(sorted(self.parts.items()))


def play(plan: Plan, desc: dict[str, Any]) -> EndState:
    support = {o["name"]: o.get("inside") or o.get("on") for o in desc.get("objects", [])
               if o.get("inside") or o.get("on")}
    parts = dict(desc.get("articulated", {}))
    after = {"open": "open", "close": "closed", "turn_on": "on", "turn_off": "off"}
    for skill, obj, target in plan:
        if skill in after:
            parts[obj] = after[skill]
        elif target is not None:
            support[obj] = target
    return EndState(support, parts)


def _xy(name: str, end: EndState, desc: dict[str, Any], depth: int = 0) -> tuple[float, float] | None:
    """Where an object or region is at the end: a moved object where its support is."""
    objects: dict[str, dict[str, Any]] = {o["name"]: o for o in desc.get("objects", [])}
    regions: dict[str, dict[str, Any]] = {r["name"]: r for r in desc.get("regions", [])}
    if depth > 10:
        return None
    moved_to = end.support.get(name)
    if (
        name in objects
        and moved_to is not None
        and moved_to != (objects[name].get("inside") or objects[name].get("on"))
    ):
        return _xy(moved_to, end, desc, depth + 1)
    if name in objects:
        below = end.support.get(name)
        if below in objects and below != name:  # resting on something that may have moved
            return _xy(below, end, desc, depth + 1)
        p = objects[name]["position"]
        return float(p[0]), float(p[1])
    if name in regions and regions[name].get("position"):
        p = regions[name]["position"]
        return float(p[0]), float(p[1])
    return None


def _zone_box(zone: str, goal: Goal, desc: dict[str, Any]) -> tuple[float, float, float, float] | None:
    """(x_lo, y_lo, x_hi, y_hi) of a table zone: the BDDL ranges' half-extents about the zone's site where
    the description lists it (what LIBERO checks), else about the table's origin (LIBERO offsets some
    tables' zones from it: the study's, by 0.2 m)."""
    x1, y1, x2, y2 = goal.zones[zone]
    hx, hy = (x2 - x1) / 2.0, (y2 - y1) / 2.0
    shown = goal.public.get(zone, zone)  # the description names the zone as the tools do (sim/regions.py)
    site = next((r.get("position") for r in desc.get("regions", []) if r["name"] == shown), None)
    if site is not None:
        cx, cy = float(site[0]), float(site[1])
    else:
        origin = (desc.get("table") or {}).get("position")
        if origin is None:
            return None
        cx, cy = origin[0] + (x1 + x2) / 2.0, origin[1] + (y1 + y2) / 2.0
    return cx - hx, cy - hy, cx + hx, cy + hy


def holds(pred: tuple[str, ...], end: EndState, goal: Goal, desc: dict[str, Any]) -> bool:
    name, *args = pred
    if name in ("open", "close", "turnon", "turnoff"):
        want = {"open": "open", "close": "closed", "turnon": "on", "turnoff": "off"}[name]
        return end.parts.get(args[0]) == want
    obj, target = args
    if name == "on" and target in goal.zones:
        box, at = _zone_box(target, goal, desc), _xy(obj, end, desc)
        if box is None or at is None:
            return False
        return box[0] <= at[0] <= box[2] and box[1] <= at[1] <= box[3]
    return end.support.get(obj) == target


# ----- planning as the agent does --------------------------------------------------------------------------
def plan_of(instruction: str, desc: dict[str, Any]) -> Plan:
    scene = scene_from_description(desc)
    return [(g.skill, g.obj, g.target) for g in ground(expand_swaps(parse(instruction), scene), scene)]


def _fmt(plan: Plan) -> str:
    return "; ".join(f"{s}({o}{', ' + t if t else ''})" for s, o, t in plan)


def _fmt_goal(goal: Goal) -> str:
    return " ".join("(" + " ".join(p) + ")" for p in goal.predicates)


def check_task(entry: dict[str, Any], goal: Goal) -> dict[str, Any]:
    desc = entry["description"]
    row: dict[str, Any] = {"suite": entry["suite"], "task": entry["task"], "instruction": entry["instruction"]}
    try:
        plan = plan_of(entry["instruction"], desc)
    except (ParseError, GroundingError) as exc:
        return {**row, "right": False, "plan": "", "goal": _fmt_goal(goal), "why": f"{type(exc).__name__}: {exc}"}
    end = play(plan, desc)
    unmet = [p for p in goal.predicates if not holds(p, end, goal, desc)]
    return {**row, "right": not unmet, "plan": _fmt(plan), "goal": _fmt_goal(goal),
            "why": "unmet: " + " ".join("(" + " ".join(p) + ")" for p in unmet) if unmet else ""}


def check_paraphrase(text: str, original: str, desc: dict[str, Any]) -> tuple[str, str, str]:
    """(verdict, plan, why): same / refused / wrong against the original's end state."""
    reference = play(plan_of(original, desc), desc)
    try:
        plan = plan_of(text, desc)
    except ParseError as exc:
        return "refused", "", f"ParseError: {exc}"
    except GroundingError as exc:
        return "refused", "", f"GroundingError: {exc}"
    if play(plan, desc).key() == reference.key():
        return "same", _fmt(plan), ""
    return "wrong", _fmt(plan), "end state differs from the original's: " + _fmt(plan_of(original, desc))


# ----- scenes ------------------------------------------------------------------------------------------
def load_snapshot(path: Path = SNAPSHOT) -> dict[tuple[str, str], dict[str, Any]]:
    data = json.loads(gzip.decompress(path.read_bytes()))
    return {(e["suite"], e["task"]): e for e in data["entries"]}


def write_snapshot(entries: dict[tuple[str, str], dict[str, Any]], path: Path = SNAPSHOT) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    body = {"note": "scene descriptions of each task's first dev start, as describe_scene returned them "
                    "(lab/bench/scene_cache.py); regenerate with python -m lab.bench.language --snapshot",
            "entries": [entries[k] for k in sorted(entries)]}
    path.write_bytes(gzip.compress(json.dumps(body, separators=(",", ":"), sort_keys=True).encode(), mtime=0))
    return path


def _scenes(quick: bool) -> tuple[dict[tuple[str, str], dict[str, Any]], list[str]]:
    import anyio

    tasks = all_tasks(SUITES)
    notes: list[str] = []
    if quick:
        scenes = load_snapshot()
        stale = sum(1 for t in tasks if (t.suite, t.name) in scenes
                    and scenes[(t.suite, t.name)].get("fingerprint") != fingerprint(t))
        notes.append(f"scenes: the committed snapshot ({len(scenes)} tasks; {stale} described by older code)")
        return scenes, notes
    scenes = anyio.run(describe_tasks, tasks)
    notes.append(f"scenes: described live or from the current cache ({len(scenes)} tasks)")
    return scenes, notes


def _live_check(scenes: dict[tuple[str, str], dict[str, Any]]) -> dict[str, Any]:
    """One task described live now: the snapshot must still give its plan."""
    import anyio

    from lab.bench.scene_cache import cached
    from sim.suites import get_task

    task = get_task(*LIVE_CHECK)
    fresh = cached(task)
    if fresh is None:
        fresh = anyio.run(describe_tasks, [task])[(task.suite, task.name)]
    snap = scenes.get(LIVE_CHECK)
    live_plan = _fmt(plan_of(fresh["instruction"], fresh["description"]))
    snap_plan = _fmt(plan_of(snap["instruction"], snap["description"])) if snap else ""
    return {"task": "/".join(LIVE_CHECK), "live_plan": live_plan, "snapshot_plan": snap_plan,
            "agrees": live_plan == snap_plan}


def run(quick: bool = False) -> BenchReport:
    t0 = time.perf_counter()
    scenes, notes = _scenes(quick)
    tasks = all_tasks(SUITES)
    rows: list[dict[str, Any]] = []
    per_suite: dict[str, list[bool]] = {}
    missing = [t for t in tasks if (t.suite, t.name) not in scenes]
    task_rows = []
    for t in tasks:
        if (t.suite, t.name) not in scenes:
            continue
        r = check_task(scenes[(t.suite, t.name)], goal_of(t))
        task_rows.append(r)
        per_suite.setdefault(t.suite, []).append(r["right"])
    para = {"dev": {"same": 0, "refused": 0, "wrong": 0}, "test": {"same": 0, "refused": 0, "wrong": 0}}
    para_rows = []
    for p in paraphrases():
        entry = scenes.get((p.suite, p.task))
        if entry is None:
            continue
        verdict, plan, why = check_paraphrase(p.text, entry["instruction"], entry["description"])
        para[p.split][verdict] += 1
        if verdict != "same":
            para_rows.append({"kind": f"paraphrase ({p.split})", "suite": p.suite, "task": p.task,
                              "instruction": p.text, "verdict": verdict, "plan": plan, "why": why})
    right = sum(r["right"] for r in task_rows)
    figures: dict[str, Any] = {
        "tasks_right": right, "tasks": len(tasks), "tasks_described": len(task_rows), "target": len(tasks),
        **{f"{s}_right": f"{sum(v)}/{len(v)}" for s, v in per_suite.items()},
    }
    for split, c in para.items():
        n = sum(c.values())
        figures[f"paraphrases_{split}"] = n
        figures[f"paraphrases_{split}_same"] = c["same"]
        figures[f"paraphrases_{split}_refused"] = c["refused"]
        figures[f"paraphrases_{split}_wrong"] = c["wrong"]
        figures[f"paraphrases_{split}_same_rate"] = round(c["same"] / n, 4) if n else 0.0
    figures["paraphrase_test_target"] = 0.95
    if quick:
        live = _live_check(scenes)
        figures["live_check_agrees"] = live["agrees"]
        notes.append(f"live check on {live['task']}: live plan {live['live_plan']!r}, snapshot plan "
                     f"{live['snapshot_plan']!r}")
    figures["seconds"] = round(time.perf_counter() - t0, 1)
    for suite, v in per_suite.items():
        rows.append({"kind": "suite", "suite": suite, "task": "", "instruction": "", "verdict": f"{sum(v)}/{len(v)}",
                     "plan": "", "why": ""})
    for r in task_rows:
        if not r["right"]:
            rows.append({"kind": "task", "suite": r["suite"], "task": r["task"], "instruction": r["instruction"],
                         "verdict": "wrong", "plan": r["plan"], "why": f"{r['why']}; goal {r['goal']}"})
    rows += para_rows
    for t in missing:
        rows.append({"kind": "task", "suite": t.suite, "task": t.name, "instruction": t.instruction,
                     "verdict": "not described", "plan": "", "why": "no scene description"})
    notes.append("plan = parse + ground over the scene description, played out over the perceived initial "
                 "state; right = every BDDL goal predicate holds at the end (the goal is read by this benchmark "
                 "only). Paraphrases: same end state as the original's plan / refused (ParseError or "
                 "GroundingError) / wrong; the test half is reported, never tuned on.")
    return BenchReport("language", figures, rows, notes=notes)


def main(argv: list[str] | None = None) -> int:
    import anyio

    ap = argparse.ArgumentParser(description="the language benchmark's scene snapshot")
    ap.add_argument("--snapshot", action="store_true",
                    help="write lab/bench/data/language_scenes.json.gz from the current cache (all 140 tasks)")
    args = ap.parse_args(argv)
    if args.snapshot:
        tasks = all_tasks(SUITES)
        scenes = anyio.run(describe_tasks, tasks)
        if len(scenes) != len(tasks):
            print(f"only {len(scenes)}/{len(tasks)} described; run python -m lab.bench.scene_cache first")
            return 3
        print(write_snapshot(scenes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
