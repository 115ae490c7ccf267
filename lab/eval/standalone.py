"""A policy alone on whole LIBERO tasks, as LIBERO's protocol measures a VLA: the task's instruction,
one of its fixed initial states, the suite's step cap, success = the task's own BDDL goal.

    python -m lab.eval.standalone --suite libero --split test --episodes 5 [--budget-min 20]

``--suite libero`` is the four standard suites (spatial, object, goal, 10); episode k of a task
starts from initial state k of the split (core/split.py: test = 25-49). The policy is given the
instruction only (``start_task``): no grounding, no subtasks, no harness. Every action passes the
safety filter, the goal is checked after every step and the episode ends at success (LIBERO's
``done``) or at the cap. Results are appended to a JSON-lines file as episodes finish, so a stopped
run resumes; the table is success per suite with a Wilson 95% interval, the average, then per task.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from core.paths import data_home
from core.split import libero_states, validate_split
from core.stats import wilson
from lab.report import markdown_table
from policies import primitives as P
from policies.safety import SafetyFilter
from sim.session import create_session
from sim.suites import LIBERO_STEP_CAPS, LIBERO_SUITES, STANDARD_SUITES, list_tasks


def suites_of(name: str) -> tuple[str, ...]:
    if name == "libero":
        return STANDARD_SUITES
    if name not in LIBERO_SUITES:
        raise SystemExit(f"unknown suite {name!r}: libero or one of {', '.join(LIBERO_SUITES)}")
    return (name,)


# the hand moved less than this in a step: it stands still (a clone at a fixed point of its own)
STILL_STEP = 0.0005  # m


def run_whole_task(session: Any, policy: Any, max_steps: int) -> dict[str, Any]:
    """One episode from the session's current state: success, steps, why it ended. A failure also
    records the goal's predicates still false (``unmet``), for how many of its last steps the hand
    stood still (``still_steps``) and whether it was open then (``open``), and says so in ``why``."""
    safety = SafetyFilter()
    obs = session.observe()
    t0 = time.monotonic()
    policy.start_task(session.instruction, obs, max_steps)
    steps, reason, still = 0, "step cap", 0
    while steps < max_steps:
        a = policy.act(obs)
        if a is None:
            reason = "policy stopped"
            break
        before = obs.robot_state
        obs = session.step(safety.filter(a, obs.robot_state))
        steps += 1
        moved = np.linalg.norm(P.eef_pose(obs.robot_state).pos - P.eef_pose(before).pos)
        still = still + 1 if moved < STILL_STEP else 0
        if session.goal_status().success:
            return {"success": True, "steps": steps, "reason": "", "wall_s": round(time.monotonic() - t0, 1)}
    st = session.goal_status()
    unmet = [p.predicate for p in st.predicates if not p.satisfied]
    is_open = P.finger_opening(obs.robot_state) > P.HAND_OPEN
    why = reason + (f", the hand still its last {still} steps ({'open' if is_open else 'closed'})" if still else "")
    return {"success": bool(st.success), "steps": steps, "reason": reason, "progress": st.progress,
            "unmet": unmet, "still_steps": still, "open": is_open,
            "why": why + (f", unmet {' '.join(unmet)}" if unmet else ""), "wall_s": round(time.monotonic() - t0, 1)}


def _done(path: Path) -> set[tuple[str, int, int]]:
    if not path.exists():
        return set()
    return {(r["suite"], r["task_index"], r["init_state"]) for r in map(json.loads, path.read_text().splitlines())}


def evaluate(policy_factory: Callable[[], Any], suites: Sequence[str], states: Sequence[int], path: Path, *,
             budget_s: float = float("inf"), log: Callable[[str], None] = print) -> int:
    """Run every (task, state) not yet in ``path``; returns how many are left."""
    policy = policy_factory()
    done = _done(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    left = 0
    for suite in suites:
        for task in list_tasks(suite):
            todo = [s for s in states if (suite, task.index, s) not in done]
            if not todo:
                continue
            if time.monotonic() - t0 > budget_s:
                left += len(todo)
                continue
            session = create_session(task, seed=todo[0], init_state=todo[0])
            try:
                for s in todo:
                    if time.monotonic() - t0 > budget_s:
                        left += 1
                        continue
                    session.reset(seed=s, init_state=s)
                    r = run_whole_task(session, policy, LIBERO_STEP_CAPS[suite])
                    row = {"policy": getattr(policy, "name", "?"), "suite": suite, "task_index": task.index,
                           "task": task.name, "init_state": s, **r}
                    with path.open("a") as f:
                        f.write(json.dumps(row) + "\n")
                    log(f"[standalone] {suite}/{task.index} state {s}: {'ok' if r['success'] else 'FAIL'} "
                        f"{r['steps']} steps {r['wall_s']}s")
            finally:
                session.close()
    return left


def tables(rows: Sequence[dict[str, Any]]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(per suite with Wilson 95% and the average, per task)."""
    per_suite, per_task = [], []
    for suite in dict.fromkeys(r["suite"] for r in rows):
        rs = [r for r in rows if r["suite"] == suite]
        ok = sum(r["success"] for r in rs)
        lo, hi = wilson(ok, len(rs))
        per_suite.append(
            {
                "suite": suite,
                "episodes": len(rs),
                "successes": ok,
                "success_%": round(100 * ok / len(rs), 1),
                "wilson_95_%": f"[{100 * lo:.1f}, {100 * hi:.1f}]",
            }
        )
        for idx in sorted({r["task_index"] for r in rs}):
            ts = [r for r in rs if r["task_index"] == idx]
            k = sum(r["success"] for r in ts)
            per_task.append(
                {
                    "suite": suite,
                    "task": idx,
                    "name": ts[0]["task"],
                    "successes": k,
                    "episodes": len(ts),
                    "success_%": round(100 * k / len(ts), 1),
                    "failures": "; ".join(f"s{r['init_state']}: {r.get('why', r['reason'])}"
                                         for r in ts if not r["success"]),
                }
            )
    if per_suite:
        per_suite.append({"suite": "average", "episodes": sum(r["episodes"] for r in per_suite),
                          "successes": sum(r["successes"] for r in per_suite),
                          "success_%": round(float(np.mean([r["success_%"] for r in per_suite])), 1),
                          "wilson_95_%": ""})
    return per_suite, per_task


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", default="bc_libero")
    ap.add_argument("--weights", default=None, help="another weight file of the policy")
    ap.add_argument("--suite", default="libero")
    ap.add_argument("--split", default="test")
    ap.add_argument("--episodes", type=int, default=5, help="initial states per task, from the split's first")
    ap.add_argument("--start", type=int, default=0, help="skip this many of the split's states")
    ap.add_argument("--budget-min", type=float, default=float("inf"))
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    from policies.registry import load_policy

    split = validate_split(args.split)
    states = libero_states(split, args.episodes, args.start)
    out = args.out or data_home() / "eval" / f"standalone-{args.policy}-{args.suite}-{split}.jsonl"

    def factory() -> Any:
        return load_policy(args.policy, **({"weights": args.weights} if args.weights else {}))

    left = evaluate(factory, suites_of(args.suite), states, out, budget_s=args.budget_min * 60,
                    log=lambda m: print(m, file=sys.stderr, flush=True))
    rows = (
        [r for r in map(json.loads, out.read_text().splitlines()) if r["init_state"] in states] if out.exists() else []
    )
    per_suite, per_task = tables(rows)
    print(f"## {args.policy} standalone, {split} split, initial states {states[0]}-{states[-1]}\n")
    print(markdown_table(per_suite))
    print()
    print(markdown_table([r for r in per_task if r["success_%"] < 80] or per_task))
    print(f"\n{left} episodes left" if left else "\ncomplete")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
