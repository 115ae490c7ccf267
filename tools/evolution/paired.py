"""Run a fixed validation set on paired seeds in the simulator: the same subtask, same seeds, once
before and once after an update. The outcome of a run is the subtask's goal predicate.

A validation set is (suite, task, policy, subtask, seeds). One simulator session serves all runs:
``reset(seed)`` gives bit-identical initial states, so a seed's two runs differ only by the update.
The evolution tools build it from a client's spec with the task resolved through the server's suite
registry (``task_spec``) and the server's way of building a scene for it (``open_sim``); the seeds are
the harness's own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from core.errors import Cancelled, InvalidInput
from policies.registry import load_policy
from policies.runner import run_policy
from sim.session import create_session
from sim.subtasks import Subtask, check_in_scene
from sim.suites import get_task
from sim.types import Perturbation, TaskSpec
from tools.evolution.validation import PairedResult


@dataclass(frozen=True)
class ValidationSet:
    suite: str
    task: str
    policy: str
    subtask: Subtask
    seeds: tuple[int, ...]
    max_steps: int = 400
    perturbation: Perturbation | None = None
    baseline_policy: str | None = None  # for routing rules: compare `policy` (after) with this (before)
    task_spec: TaskSpec | None = None  # resolved by the caller; None: the shipped suites' task of that name
    open_sim: Callable[[TaskSpec, int, Perturbation | None], Any] | None = field(default=None, compare=False)

    def to_dict(self) -> dict[str, Any]:
        return {"suite": self.suite, "task": self.task, "policy": self.policy, "subtask": self.subtask.to_dict(),
                "seeds": list(self.seeds), "max_steps": self.max_steps,
                "perturbation": self.perturbation.to_dict() if self.perturbation else None,
                "baseline_policy": self.baseline_policy}


@dataclass
class Runner:
    """Owns one session for the validation; ``run(policy, seed)`` → success of the subtask."""

    vs: ValidationSet
    progress: Callable[[float, float | None, str | None], None] | None = None
    cancelled: Callable[[], bool] | None = None
    _session: Any = None
    done: int = 0
    details: list[dict[str, Any]] = field(default_factory=list)

    def __enter__(self) -> Runner:
        task = self.vs.task_spec or get_task(self.vs.suite, self.vs.task)
        if self.vs.open_sim is not None:
            self._session = self.vs.open_sim(task, self.vs.seeds[0], self.vs.perturbation)
        else:
            self._session = create_session(task, seed=self.vs.seeds[0], perturbation=self.vs.perturbation)
        try:
            check_in_scene(self.vs.subtask, self._session.scene_names())
        except InvalidInput as exc:
            self._session.close()
            raise InvalidInput(exc.message, field=f"validation.subtask.{exc.field}", details=exc.details) from None
        return self

    def __exit__(self, *exc: object) -> None:
        if self._session is not None:
            self._session.close()

    def run(self, policy_name: str, seed: int, phase: str) -> bool:

        if self.cancelled is not None and self.cancelled():
            raise Cancelled("validation cancelled")
        self._session.reset(seed=seed)
        rollout = run_policy(self._session, load_policy(policy_name), self.vs.subtask, self.vs.max_steps,
                             record=False, cancelled=self.cancelled)
        self.done += 1
        self.details.append({"phase": phase, "seed": seed, "policy": policy_name, "success": rollout.success,
                             "steps": rollout.steps, "failure_reason": rollout.failure_reason})
        if self.progress is not None:
            self.progress(self.done, 2 * len(self.vs.seeds), f"{phase} seed {seed}: "
                          f"{'success' if rollout.success else rollout.failure_reason}")
        return rollout.success


def paired_validation(vs: ValidationSet, apply: Callable[[], None], revert: Callable[[], None], *,
                      progress: Callable[[float, float | None, str | None], None] | None = None,
                      cancelled: Callable[[], bool] | None = None) -> tuple[PairedResult, list[dict[str, Any]]]:
    """Outcomes before (current setting) and after ``apply()``. Leaves the update applied; the caller
    decides and calls ``revert()`` to undo it. On any error the update is reverted first."""
    with Runner(vs, progress, cancelled) as r:
        before_policy = vs.baseline_policy or vs.policy
        before = tuple(r.run(before_policy, s, "before") for s in vs.seeds)
        apply()
        try:
            after = tuple(r.run(vs.policy, s, "after") for s in vs.seeds)
        except BaseException:
            revert()
            raise
    return PairedResult(vs.seeds, before, after), r.details
