"""Measure a learned policy's success per skill in real LIBERO sessions.

Success is the subtask's BDDL goal predicate, checked by the simulator after every step (the rollout
stops at the first success, as the policy runner does). Evaluation starts are the dev-split starts
``lab.dev_starts`` keeps for measurements (LIBERO initial states 24..20, layout seeds from 500), apart
from those the demos start from, so in-distribution figures are on held-out layouts of the trained
scenes and no figure shipped in a card touches the test split.

Start conditions:
* ``default`` — LIBERO's default robot configuration (what the demos had);
* ``robot_init`` — the session's robot-initialisation perturbation (joint offsets) at a severity;
* any other perturbation category of ``sim.types.PERTURBATION_CATEGORIES`` likewise;
* ``+arm_start`` appended when the spec first moves the arm near the part (``DemoSpec.arm_start``),
  then ``+<variant>`` when the spec names its start (``DemoSpec.variant``, e.g. ``+partly_open``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lab.dev_starts import MEASURE_SEED0, measure_start
from lab.train.dataset import DemoSpec, prepare_start
from policies.runner import run_policy
from sim.session import create_session
from sim.suites import get_task
from sim.types import Perturbation


@dataclass(frozen=True)
class EvalCase:
    """One row of the measurement: a spec (scene + subtask) under a start condition."""

    spec: DemoSpec
    condition: str = "default"  # "default" or a perturbation category
    severity: float = 0.0
    label: str = ""  # e.g. "in_distribution", "unseen_scene", "perturbed_start"
    n: int | None = None  # episodes for this case (None: the caller's n)


def rollout(session: Any, policy: Any, spec: DemoSpec, *, seed: int, init_state: int | None,
            max_steps: int | None = None) -> dict[str, Any]:
    """One episode of ``policy`` on ``spec.subtask`` through the policy runner (safety filter,
    success checked after every step); returns success, steps, failure reason, clipped actions."""

    rng = np.random.default_rng(seed)
    session.reset(seed=seed, init_state=init_state)
    prepare_start(session, spec, rng)
    budget: int = max_steps if max_steps else int(getattr(policy, "horizon", 400))
    r = run_policy(session, policy, spec.subtask, budget, record=False)
    return {"success": bool(r.success), "steps": r.steps, "reason": r.failure_reason or "",
            "clipped": r.clipped_actions}


def evaluate_cases(policy_factory: Callable[[], Any], cases: Sequence[EvalCase], *, n: int = 10,
                   seed: int = MEASURE_SEED0, log: Callable[[str], None] = print, max_steps: int | None = None,
                   on_row: Callable[[dict[str, Any]], None] | None = None,
                   session_factory: Callable[..., Any] | None = None) -> list[dict[str, Any]]:
    """Run ``n`` episodes per case, one session per (scene, condition), and return one row per case."""

    if session_factory is None:

        session_factory = create_session
    policy = policy_factory()
    rows: list[dict[str, Any]] = []
    groups: dict[tuple[str, str, str, float], list[EvalCase]] = {}
    for c in cases:
        groups.setdefault((c.spec.suite, str(c.spec.task), c.condition, c.severity), []).append(c)
    for (suite, task_name, condition, severity), group in groups.items():
        task = get_task(suite, int(task_name) if task_name.isdigit() else task_name)
        pert = None if condition == "default" else Perturbation(condition, severity)
        session = session_factory(task, seed=seed, perturbation=pert)
        try:
            n_init = getattr(session, "n_init_states", 0)
            for case in group:
                t0 = time.monotonic()
                results = []
                n_case = case.n if case.n is not None else n
                starts = [measure_start(i, n_init, seed) for i in range(n_case)]
                for start in starts:
                    results.append(rollout(session, policy, case.spec, **start, max_steps=max_steps))
                succ = sum(r["success"] for r in results)
                steps = [r["steps"] for r in results if r["success"]]
                row = {
                    "policy": policy.name,
                    "skill": case.spec.subtask.skill,
                    "object": case.spec.subtask.obj,
                    "target": case.spec.subtask.target,
                    "scene": f"{suite}/{task_name}",
                    # a spec whose arm is first moved near the part (DemoSpec.arm_start) is its own condition
                    "condition": (condition if condition == "default" else f"{condition}@{severity:g}")
                    + ("+arm_start" if case.spec.arm_start else "")
                    + (f"+{case.spec.variant}" if case.spec.variant else ""),
                    "distribution": case.label,
                    "episodes": n_case,
                    "successes": succ,
                    "success_rate": succ / n_case,
                    "mean_steps_success": float(np.mean(steps)) if steps else None,
                    "seeds": [st["seed"] for st in starts],
                    "init_states": [st["init_state"] for st in starts],
                    "episode_success": [bool(r["success"]) for r in results],
                    "failure_reasons": sorted({r["reason"] for r in results if r["reason"]}),
                    "clipped_actions": int(sum(r["clipped"] for r in results)),
                    "step_budget": max_steps or getattr(policy, "horizon", 400),
                }
                rows.append(row)
                if on_row is not None:  # e.g. store it now: a long measurement keeps what it has done
                    on_row(row)
                log(f"[eval] {policy.name} {case.spec.key} [{row['condition']}, {case.label}]: "
                    f"{succ}/{n_case} ({time.monotonic() - t0:.0f}s)")
        finally:
            session.close()
    return rows
