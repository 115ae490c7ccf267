"""bc_libero measured on the dev split: the rows its card is generated from (lab/bench/libero_card.py).

Two kinds of row, both from LIBERO's fixed initial states of the dev split (core/split.py):

* subtask rows — the harness's use: each task's subtasks, in the order the expert's plan puts them
  (the plan decides only *what* is asked, as the harness's planner would), each run by the policy
  through ``policies.runner.run_policy`` as a grounded subtask with its templated wording. A subtask
  the policy fails is then completed by the expert, unrecorded, so the next one starts where it would
  in a working episode; every subtask is one trial.
* task rows — the standalone use: the task's instruction alone, LIBERO's step cap (lab/eval/standalone.py).

Rows are appended to JSON-lines files under the data home as they finish; a rerun resumes. The states
measured by default are the dev states the shipped recipe holds out of training (lab/train/libero.py
HELD_OUT_STATES): a card measured on trained states would claim what was memorised.

    python -m lab.bench.libero_policy --states 2 --budget-min 20 [--suite S]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from core.paths import data_home
from core.split import assert_dev, libero_states
from lab.bench.expert import skill_kind
from lab.eval.standalone import run_whole_task
from lab.expert.episode import plan_task, run_subtask
from lab.expert.plan import scene_model
from lab.train.libero import HELD_OUT_STATES
from policies.learned.instructions import subtask_wordings
from policies.runner import run_policy
from sim.session import create_session
from sim.subtasks import Subtask
from sim.suites import LIBERO_STEP_CAPS, STANDARD_SUITES, list_tasks
from sim.types import TaskSpec

SUBTASK_STEPS = 400  # the harness's per-subtask budget (agent/outcomes.py)


def rows_path(kind: str, policy: str) -> Path:
    return data_home() / "bench" / f"{policy}-{kind}-dev.jsonl"


def _read(path: Path) -> list[dict[str, Any]]:
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()] if path.exists() else []


def subtask_trials(session: Any, policy: Any, task: TaskSpec, state: int) -> list[dict[str, Any]]:
    """Every planned subtask of one (task, state) by the policy, the expert completing what it fails."""
    import numpy as np

    session.reset(seed=state, init_state=state)
    plan = plan_task(session)
    env = session.ground_truth()["env"]
    drawers = [r for r, part in scene_model(env, session.evaluate).opener.items() if r == part]
    out = []
    # the plan reads the task file, whose zone names can give the answer away: the policy, like the harness,
    # is given (and the row records) the name the session shows for the zone (sim/regions.py)
    public = session.region_aliases()
    for i, st in enumerate(plan):
        target = public.get(st.target, st.target) if st.target else None
        worded = Subtask(st.skill, st.obj, target, subtask_wordings(Subtask(st.skill, st.obj, target))[0])
        r = run_policy(session, policy, worded, SUBTASK_STEPS, record=False, finish_steps=20)
        out.append({"suite": task.suite, "task_index": task.index, "task": task.name, "init_state": state,
                    "step": i, "skill": st.skill, "object": st.obj, "target": target,
                    "kind": skill_kind(st, env.objects_dict, drawers), "success": bool(r.success),
                    "steps": r.steps, "reason": r.failure_reason or ""})
        if not r.success:  # the expert finishes it, unrecorded, so the next subtask starts as it would
            run_subtask(session, st, i, max_steps=600, noise=0.0, rng=np.random.default_rng(state), on_step=None)
    return out


def measure(policy_factory: Callable[[], Any], tasks: Sequence[TaskSpec], states: Sequence[int], *,
            budget_s: float = float("inf"), subtasks: bool = True, whole: bool = True,
            log: Callable[[str], None] = print) -> int:
    """Append the missing subtask and task rows of ``tasks`` x dev ``states``; returns episodes left."""
    assert_dev(states, "init_state")
    policy = policy_factory()
    name = getattr(policy, "name", "policy")
    sub_path, task_path = rows_path("subtasks", name), rows_path("tasks", name)
    sub_done = {(r["suite"], r["task_index"], r["init_state"]) for r in _read(sub_path)}
    task_done = {(r["suite"], r["task_index"], r["init_state"]) for r in _read(task_path)}
    sub_path.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    left = 0
    for task in tasks:
        todo = [(s, k) for s in states for k, want, done in (("sub", subtasks, sub_done), ("task", whole, task_done))
                if want and (task.suite, task.index, s) not in done]
        if not todo:
            continue
        if time.monotonic() - t0 > budget_s:
            left += len(todo)
            continue
        session = create_session(task, seed=todo[0][0], init_state=todo[0][0])
        try:
            for s, kind in todo:
                if time.monotonic() - t0 > budget_s:
                    left += 1
                    continue
                if kind == "sub":
                    rows = subtask_trials(session, policy, task, s)
                    path = sub_path
                else:
                    session.reset(seed=s, init_state=s)
                    rows = [{"policy": name, "suite": task.suite, "task_index": task.index, "task": task.name,
                             "init_state": s, **run_whole_task(session, policy, LIBERO_STEP_CAPS[task.suite])}]
                    path = task_path
                with path.open("a") as f:
                    f.writelines(json.dumps(r) + "\n" for r in rows)
                log(f"[{name}] {task.suite}/{task.index} s{s} {kind}: "
                    + " ".join("ok" if r["success"] else "FAIL" for r in rows))
        finally:
            session.close()
    return left


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", default="bc_libero")
    ap.add_argument("--suite", action="append", help="suites to measure (default: the recipe's four standard ones)")
    ap.add_argument("--states", type=int, default=2, help="dev initial states per task, from --start on")
    ap.add_argument("--start", type=int, default=HELD_OUT_STATES[0],
                    help="the first dev state measured (default: the first one held out of training)")
    ap.add_argument("--budget-min", type=float, default=20.0)
    ap.add_argument("--no-subtasks", action="store_true")
    ap.add_argument("--no-tasks", action="store_true")
    args = ap.parse_args(argv)
    from policies.registry import load_policy

    tasks = [t for s in (args.suite or STANDARD_SUITES) for t in list_tasks(s)]
    left = measure(lambda: load_policy(args.policy), tasks, libero_states("dev", args.states, args.start),
                   budget_s=args.budget_min * 60, subtasks=not args.no_subtasks, whole=not args.no_tasks,
                   log=lambda m: print(m, file=sys.stderr, flush=True))
    print(f"{left} left")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
