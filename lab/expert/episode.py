"""The privileged expert on a whole LIBERO task: plan from the goal, run each subtask, verify.

    run = run_task(session)                      # from the session's current state
    run.success, run.outcomes, run.steps

Each planned subtask (lab/expert/plan.py) is run by a fresh :class:`PrivilegedExpert` until its motion
ends or its step cap; a subtask whose predicate does not hold then is planned once more from where
it stopped (the expert re-reads the true state: a bowl that slipped is grasped again), so the
demonstrations contain recoveries as well as clean runs. A subtask whose predicate already holds
when its turn comes costs nothing. Success is the task's own BDDL goal (``session.goal_status()``).

``on_step(obs, action, index, subtask)`` sees every step before it is executed: the observation the
expert acted on, its clean action and which subtask it belongs to (demo collection records these);
``noise`` adds DART-style Gaussian noise to the executed arm action only.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from core.errors import OutOfCompetence
from lab.expert.expert import PrivilegedExpert
from lab.expert.plan import goal_subtasks, scene_model
from sim.goals import goal_predicates
from sim.subtasks import Subtask
from sim.types import Observation

StepFn = Callable[[Observation, np.ndarray, int, Subtask], None]
NOISE_SCALE = np.array([1, 1, 1, 0.5, 0.5, 0.5])  # rotation noise at half the translation's


@dataclass
class SubtaskOutcome:
    subtask: Subtask
    success: bool
    steps: int
    tries: int
    reason: str = ""  # why it failed ("" on success): refused, step cap, predicate false
    log: list[str] = field(default_factory=list)  # the expert's own notes (timed-out moves, slides)


@dataclass
class TaskRun:
    success: bool
    steps: int
    outcomes: list[SubtaskOutcome] = field(default_factory=list)

    @property
    def plan(self) -> list[Subtask]:
        return [o.subtask for o in self.outcomes]


def plan_task(session: Any) -> list[Subtask]:
    """The expert's ordered subtasks for the session's task, from its goal and the scene now."""
    env = session.ground_truth()["env"]
    return goal_subtasks(goal_predicates(env), scene_model(env, session.evaluate))


def holds(session: Any, subtask: Subtask) -> bool:
    return bool(session.evaluate([subtask.predicate])[0].satisfied)


def run_subtask(session: Any, subtask: Subtask, index: int, *, max_steps: int, noise: float,
                rng: np.random.Generator, on_step: StepFn | None, log: list[str] | None = None) -> tuple[int, str]:
    """One expert motion for ``subtask``; returns (steps taken, failure reason or ""); the expert's
    notes are appended to ``log``."""
    expert = PrivilegedExpert(session)
    obs = session.observe()
    try:
        expert.reset(subtask, obs)
    except OutOfCompetence as exc:
        return 0, f"refused: {exc.message}"
    steps, reason = max_steps, ""
    for k in range(max_steps):
        a = expert.act(obs)
        if a is None:
            steps = k
            reason = "" if holds(session, subtask) else "motion ended, predicate false"
            break
        a = np.clip(np.asarray(a, float), -1.0, 1.0)
        if on_step is not None:
            on_step(obs, a, index, subtask)
        executed = a.copy()
        if noise > 0:
            executed[:6] += rng.normal(scale=noise, size=6) * NOISE_SCALE
        obs = session.step(np.clip(executed, -1.0, 1.0))
    else:
        reason = "" if holds(session, subtask) else f"step cap {max_steps}"
    if log is not None and expert.ctx is not None:
        log.extend(expert.ctx.log)
    return steps, reason


def run_task(session: Any, *, noise: float = 0.0, rng: np.random.Generator | None = None,
             max_steps_each: int = 600, tries: int = 2, on_step: StepFn | None = None,
             plan: list[Subtask] | None = None) -> TaskRun:
    """Run the plan from the session's current state; a final pass retries any subtask whose
    predicate a later one undid (a drawer pushed back part way by the hand that filled it)."""
    rng = rng if rng is not None else np.random.default_rng(0)
    plan = plan if plan is not None else plan_task(session)
    outcomes: list[SubtaskOutcome] = []
    total = 0
    for i, st in enumerate(plan):
        outcomes.append(_attempt(session, st, i, tries, max_steps_each, noise, rng, on_step))
        total += outcomes[-1].steps
    for i, st in enumerate(plan):
        if outcomes[i].success and not holds(session, st):
            again = _attempt(session, st, i, 1, max_steps_each, noise, rng, on_step)
            outcomes[i] = SubtaskOutcome(st, again.success, outcomes[i].steps + again.steps,
                                         outcomes[i].tries + again.tries,
                                         again.reason and f"undone later; {again.reason}")
            total += again.steps
    return TaskRun(bool(session.goal_status().success), total, outcomes)


def _attempt(session: Any, st: Subtask, index: int, tries: int, max_steps: int, noise: float,
             rng: np.random.Generator, on_step: StepFn | None) -> SubtaskOutcome:
    steps, reason, k = 0, "", 0
    notes: list[str] = []
    for k in range(1, tries + 1):
        if holds(session, st):
            return SubtaskOutcome(st, True, steps, k - 1, log=notes)
        n, reason = run_subtask(session, st, index, max_steps=max_steps, noise=noise, rng=rng, on_step=on_step,
                                log=notes)
        steps += n
        if not reason:
            return SubtaskOutcome(st, True, steps, k, log=notes)
        if reason.startswith("refused"):
            break
    return SubtaskOutcome(st, False, steps, k, reason, notes)
