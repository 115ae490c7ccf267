"""`roboharness bench expert`: the privileged expert on every LIBERO task, per skill, on dev states.

Every task of LIBERO's five suites is planned from its goal (lab/expert/plan.py) and run by the
expert from LIBERO's fixed initial states of the dev split (core/split.py); each planned subtask is
one trial of its skill kind (``skill_kind``: the skill and what it acts on, e.g. ``pick_place_in:
basket`` or ``open:drawer``). A subtask after a failed one still counts: it starts from wherever the
failure left the scene, as the demonstrations would.

The sweep is long (130 tasks), so every finished (task, initial state) is appended to a JSON-lines
file under the data home at once and a rerun skips what is there: ``--budget-min`` stops a chunk in
time and the next call resumes. ``--quick`` runs one state of a pick-and-place task and of an articulated one.

    python -m lab.bench.expert --states 2 --budget-min 20     # a resumable chunk of the full sweep
    roboharness bench expert [--quick]                          # the table from what has been measured
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from core.paths import data_home
from core.split import assert_dev, libero_states
from core.stats import wilson
from lab.expert.episode import run_task
from lab.expert.plan import scene_model
from lab.report import BenchReport
from sim.session import create_session
from sim.subtasks import Subtask
from sim.suites import LIBERO_SUITES, list_tasks
from sim.types import TaskSpec

TARGET = 0.95
# quick (lab/bench/quick.py): one pick-and-place task and one articulated one
QUICK_TASKS = {"libero_goal": 8, "libero_90": 33}


def results_path(states: int) -> Path:
    return data_home() / "bench" / f"expert-sweep-{states}states.jsonl"


def _base(name: str) -> str:
    """The type of a named thing: its name up to the instance number (plate_1 -> plate)."""
    return re.sub(r"_\d+(_.*)?$", "", name)


def skill_kind(st: Subtask, objects: Iterable[str], drawers: Iterable[str] = ()) -> str:
    """The skill and the kind of thing it acts on: what the benchmark's rows group by (a drawer of any
    cabinet is a drawer: ``drawers`` are the regions that carry their own slide joint)."""
    objects = set(objects)
    if st.skill == "pick_place_in" and st.target in set(drawers):
        return f"{st.skill}:drawer"
    if st.skill in ("open", "close"):
        return f"{st.skill}:{'drawer' if st.obj.endswith('_region') else _base(st.obj)}"
    if st.skill in ("turn_on", "turn_off"):
        return f"{st.skill}:{_base(st.obj)}"
    assert st.target is not None
    if st.target in objects:
        return f"{st.skill}:{_base(st.target)}"
    m = re.match(r"^(.*?)_\d+_(.*)$", st.target)
    if m:  # a fixture's region: the fixture type and the region's kind
        region = m.group(2).removesuffix("_region")
        if region.endswith("contain") and region != "contain":
            region = "compartment"
        return f"{st.skill}:{m.group(1)}:{region}"
    return f"{st.skill}:table_region"


def _done(path: Path) -> set[tuple[str, int, int]]:
    if not path.exists():
        return set()
    out = set()
    for line in path.read_text().splitlines():
        if line.strip():
            r = json.loads(line)
            out.add((r["suite"], int(r["task_index"]), int(r["init_state"])))
    return out


def sweep(tasks: Sequence[TaskSpec], states: Sequence[int], path: Path, *, budget_s: float = float("inf"),
          log: Callable[[str], None] = print) -> int:
    """Run the expert on every (task, state) not yet in ``path``; returns how many are still to do."""
    assert_dev(states, "init_state")
    done = _done(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    left = 0
    for task in tasks:
        todo = [s for s in states if (task.suite, task.index, s) not in done]
        if not todo:
            continue
        if time.monotonic() - t0 > budget_s:
            left += len(todo)
            continue
        session = create_session(task, seed=0, init_state=todo[0])
        try:
            for s in todo:
                if time.monotonic() - t0 > budget_s:
                    left += 1
                    continue
                t1 = time.monotonic()
                session.reset(seed=s, init_state=s)
                run = run_task(session)
                env = session.ground_truth()["env"]
                objects = env.objects_dict
                drawers = [r for r, part in scene_model(env, session.evaluate).opener.items() if r == part]
                row = {"suite": task.suite, "task_index": task.index, "task": task.name, "init_state": s,
                       "success": run.success, "steps": run.steps, "wall_s": round(time.monotonic() - t1, 1),
                       "subtasks": [{"skill": o.subtask.skill, "obj": o.subtask.obj, "target": o.subtask.target,
                                     "kind": skill_kind(o.subtask, objects, drawers), "success": o.success,
                                     "steps": o.steps, "tries": o.tries, "reason": o.reason,
                                     "log": o.log[-4:]}
                                    for o in run.outcomes]}
                with path.open("a") as f:
                    f.write(json.dumps(row) + "\n")
                log(f"[expert] {task.suite}/{task.index} {task.name[:60]} state {s}: "
                    f"{'ok' if run.success else 'FAIL'} {run.steps} steps {row['wall_s']}s "
                    + "; ".join(f"{o.subtask.skill} {o.subtask.obj}->{o.subtask.target}: {o.reason}"
                                for o in run.outcomes if not o.success))
        finally:
            session.close()
    return left


def skill_rows(lines: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per skill kind: trials, successes, Wilson interval, the tasks it failed on."""
    by: dict[str, list[tuple[dict[str, Any], dict[str, Any]]]] = {}
    for line in lines:
        for st in line["subtasks"]:
            by.setdefault(st["kind"], []).append((line, st))
    rows = []
    for kind in sorted(by):
        items = by[kind]
        ok = sum(st["success"] for _, st in items)
        lo, hi = wilson(ok, len(items))
        fails = sorted({f"{ln['suite']}/{ln['task_index']}@{ln['init_state']}: {st['reason']}"
                        for ln, st in items if not st["success"]})
        objs = sorted({_base(st["obj"]) for _, st in items})
        rows.append({"skill_kind": kind, "trials": len(items), "successes": ok, "success_rate": ok / len(items),
                     "wilson_95": [round(lo, 3), round(hi, 3)], "meets_target": ok / len(items) >= TARGET,
                     "objects": ", ".join(objs), "failures": "; ".join(fails[:6]) + (" ..." if len(fails) > 6 else "")})
    return rows


def all_tasks(suites: Sequence[str] = LIBERO_SUITES) -> list[TaskSpec]:
    return [t for s in suites for t in list_tasks(s)]


def report(lines: Sequence[dict[str, Any]], states: int) -> BenchReport:
    rows = skill_rows(lines)
    tasks_ok = [ln["success"] for ln in lines]
    figures = {
        "episodes": len(lines),
        "tasks": len({(ln["suite"], ln["task_index"]) for ln in lines}),
        "task_success_rate": float(np.mean(tasks_ok)) if tasks_ok else None,
        "skill_kinds": len(rows),
        "skill_kinds_at_target": sum(r["meets_target"] for r in rows),
        "success_by_skill_kind": {r["skill_kind"]: r["success_rate"] for r in rows},
        "mean_steps": float(np.mean([ln["steps"] for ln in lines])) if lines else None,
        "mean_wall_s_per_episode": float(np.mean([ln["wall_s"] for ln in lines])) if lines else None,
    }
    below = [r["skill_kind"] for r in rows if not r["meets_target"]]
    notes = [
        "privileged expert (ground truth; demonstrations only); every task of LIBERO's five suites planned "
        "from its BDDL goal; each planned subtask is one trial of its skill kind",
        f"initial states: dev split, the first {states} of each task (core/split.py)",
        f"target {TARGET:.0%} per skill kind; below it: {', '.join(below) if below else 'none'}",
        "failed tasks: " + ", ".join(sorted({f"{ln['suite']}/{ln['task_index']}" for ln in lines
                                             if not ln["success"]})),
    ]
    return BenchReport("expert", figures, rows, notes)


def run(quick: bool = False, states: int | None = None, budget_s: float = float("inf")) -> BenchReport:
    n = states or (1 if quick else 2)
    if quick:
        tasks = [t for s, i in QUICK_TASKS.items() for t in list_tasks(s)[i:i + 1]]
        path = data_home() / "bench" / "expert-quick.jsonl"
    else:
        tasks, path = all_tasks(), results_path(n)
    left = sweep(tasks, libero_states("dev", n), path, budget_s=budget_s,
                 log=lambda m: print(m, file=sys.stderr, flush=True))
    keys = {(t.suite, t.index) for t in tasks}
    lines = [json.loads(x) for x in path.read_text().splitlines() if x.strip()] if path.exists() else []
    lines = [ln for ln in lines if (ln["suite"], ln["task_index"]) in keys]
    rep = report(lines, n)
    if left:
        rep.notes.append(f"{left} (task, state) episodes not yet run (budget reached); rerun to resume")
    return rep


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--states", type=int, default=2, help="dev initial states per task (from 0)")
    ap.add_argument("--budget-min", type=float, default=20.0, help="stop starting episodes after this")
    ap.add_argument("--suite", action="append", help="only these suites")
    ap.add_argument("--task", type=int, action="append", help="only these task indices (with one --suite)")
    ap.add_argument("--out", type=Path, help="JSON-lines file (default: the data home's sweep file)")
    args = ap.parse_args(argv)
    tasks = all_tasks(args.suite or LIBERO_SUITES)
    if args.task:
        tasks = [t for t in tasks if t.index in args.task]
    path = args.out or results_path(args.states)
    left = sweep(tasks, libero_states("dev", args.states), path, budget_s=args.budget_min * 60)
    lines = [json.loads(x) for x in path.read_text().splitlines() if x.strip()]
    rep = report(lines, args.states)
    print(rep.table())
    print(json.dumps(rep.figures, indent=1))
    print(f"{left} episodes left")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
