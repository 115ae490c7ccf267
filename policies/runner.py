"""Run one policy on one subtask in a session: competence check, reset, safe stepping, outcome.

    rollout = run_policy(session, policy, subtask, max_steps=400, record_images_every=10)
    rollout.success, rollout.steps, rollout.failure_reason, rollout.trajectory

Success comes only from the simulator's goal predicate (``session.evaluate([subtask.predicate])``),
checked after every step. The runner drives the policy through two wrappers: every action passes
the safety filter (``policies.safety.SafePolicy``), and the rollout is recorded as
``memory_store.records.TrajectoryRecord`` nodes (``policies.recording.RecordingPolicy``) so the
memory store can take it as is. What the policy reads (its cameras), how long it may finish its
motion, its own failure reason and its log are what it declares on ``policies.port.Policy``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import NDArray

from core import phases
from core.errors import NotFound, OutOfCompetence, PolicyUnavailable, RoboHarnessError, SimulationError
from memory_store.records import TrajectoryRecord
from policies.port import Policy
from policies.recording import RecordingPolicy
from policies.safety import SafePolicy, SafetyFilter
from sim.port import SimSession
from sim.subtasks import Subtask
from sim.types import Observation

FailureReason = Literal["timeout", "out_of_competence", "unavailable", "policy_done_without_success", "cancelled",
                        "emergency_stop", "policy_error", "simulation_error"]
FAILURE_REASONS: tuple[FailureReason, ...] = get_args(FailureReason)
ProgressFn = Callable[[int, int, str], None]


@dataclass(kw_only=True)
class Rollout:
    """The outcome of one policy run. ``failure_reason`` is None on success, else one of FAILURE_REASONS."""

    policy: str
    subtask: Subtask
    success: bool
    steps: int
    failure_reason: FailureReason | None
    message: str
    terminal_robot_state: NDArray[np.float64]
    clipped_actions: int
    safety: dict[str, Any]
    duration_s: float
    trajectory: TrajectoryRecord | None = None
    policy_log: list[str] = field(default_factory=list)
    # a refusal's missing perceived states that another skill could give, e.g. [["is-open", drawer region]]
    blocked_by: list[list[str]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "policy": self.policy,
            "subtask": self.subtask.to_dict(),
            "success": self.success,
            "steps": self.steps,
            "failure_reason": self.failure_reason,
            "message": self.message,
            "terminal_robot_state": [float(v) for v in self.terminal_robot_state],
            "clipped_actions": self.clipped_actions,
            "safety": self.safety,
            "duration_s": self.duration_s,
            "blocked_by": self.blocked_by,
        }


def _blockers(exc: RoboHarnessError) -> list[list[str]]:
    return [[str(x) for x in f] for f in exc.details.get("blocked_by", [])]


def _already_holds(session: SimSession, subtask: Subtask) -> bool:
    """Whether the subtask's goal predicate holds now; False when it names something the scene lacks
    (the policy's own check then says so)."""
    try:
        return bool(session.evaluate([subtask.predicate])[0].satisfied)
    except NotFound:
        return False


def run_policy(
    session: SimSession,
    policy: Policy,
    subtask: Subtask,
    max_steps: int,
    *,
    progress: ProgressFn | None = None,
    cancelled: Callable[[], bool] | None = None,
    record_images_every: int = 0,
    safety: SafetyFilter | None = None,
    stop_on_success: bool = True,
    record: bool = True,
    progress_every: int = 10,
    finish_steps: int = 0,
) -> Rollout:
    """Run ``policy`` on ``subtask`` for at most ``max_steps`` simulator steps.

    Ends when the goal predicate holds (if ``stop_on_success``), the policy returns None, the budget
    runs out, ``cancelled()`` turns true, or the emergency stop is set. A policy that says before
    acting that it cannot do the subtask (``check`` raising OutOfCompetence) costs no step.

    ``finish_steps`` > 0 lets a policy that reached the goal mid-motion (e.g. still holding the bowl
    it has set on the plate, or the drawer handle it pulled) finish its release and retreat for up
    to that many more steps, so the next policy does not start with the hand closed on something;
    success is then re-checked at the end, so a release that undoes the goal is reported as failure.
    A policy whose motion ends by itself (``act`` returns None) may raise that bound with its own
    ``Policy.finish_steps``.
    """
    if max_steps < 1:
        raise ValueError("max_steps must be >= 1")
    safety = safety or SafetyFilter()
    t0 = time.monotonic()
    name = policy.name
    safe = SafePolicy(policy, safety)
    recorder = RecordingPolicy(safe, session, record_images_every=record_images_every, t0=t0) if record else None
    acting: Policy = safe if recorder is None else recorder  # the runner drives only this
    obs = session.observe()

    def unmoved(success: bool, reason: FailureReason | None, message: str, blocked_by: list[list[str]]) -> Rollout:
        """The outcome of a run that took no step and asked for no action."""
        return Rollout(policy=name, subtask=subtask, success=success, steps=0, failure_reason=reason,
                       message=message, terminal_robot_state=np.asarray(obs.robot_state, float).copy(),
                       clipped_actions=0, safety=safety.report.to_dict(), duration_s=time.monotonic() - t0,
                       blocked_by=blocked_by)

    def finish(success: bool, steps: int, reason: FailureReason | None, message: str,
               blocked_by: list[list[str]] | None = None) -> Rollout:
        trajectory = recorder.trajectory(success) if recorder is not None else None
        log = list(policy.log)
        return Rollout(policy=name, subtask=subtask, success=success, steps=steps, failure_reason=reason,
                       message=message,
                       terminal_robot_state=np.asarray(session.observe().robot_state, float).copy(),
                       clipped_actions=safety.report.clipped, safety=safety.report.to_dict(),
                       duration_s=time.monotonic() - t0, trajectory=trajectory, policy_log=log,
                       blocked_by=blocked_by or [])

    def stepped(o: Observation) -> None:
        if recorder is not None:
            recorder.stepped(o)

    def finish_motion(steps: int) -> Rollout:
        nonlocal obs
        reached_at = steps
        for _ in range(max(finish_steps, policy.finish_steps)):
            if safety.stopped or (cancelled is not None and cancelled()):
                break
            try:
                action = acting.act(obs)
            except Exception:  # the goal was reached; a failing wrap-up must not hide that
                break
            if action is None:
                break
            try:
                obs = session.step(action)
            except SimulationError:
                break
            steps += 1
            stepped(obs)
        ok = session.evaluate([subtask.predicate])[0].satisfied
        if ok:
            return finish(True, steps, None, f"goal predicate holds (reached at step {reached_at}, then "
                                             f"{steps - reached_at} steps to release and retreat)")
        return finish(False, steps, "policy_done_without_success",
                      f"the goal held at step {reached_at} but no longer after the policy's release")

    def seen(o: Observation) -> Observation:
        """Render what this policy reads: image policies get their cameras each step, others none."""
        return session.observe(cameras=policy.cameras, size=policy.image_size) if policy.cameras else o

    if _already_holds(session, subtask):
        # nothing to do (a redo of a subtask whose effect came back by itself, a goal reached earlier):
        # no policy is asked, no step taken
        return unmoved(True, None, f"{subtask.predicate} already held before the policy acted: nothing done",
                       [])
    obs = seen(obs)
    acting.bind_scene_map(session.region_positions())
    try:
        with phases.timed("policy"):
            acting.check(subtask, obs)
    except (OutOfCompetence, PolicyUnavailable) as exc:
        reason: FailureReason = "unavailable" if isinstance(exc, PolicyUnavailable) else "out_of_competence"
        return unmoved(False, reason, exc.message, _blockers(exc))
    try:
        with phases.timed("policy"):
            acting.reset(subtask, obs)
    except OutOfCompetence as exc:
        return finish(False, 0, "out_of_competence", exc.message, _blockers(exc))
    except PolicyUnavailable as exc:
        return finish(False, 0, "unavailable", exc.message)
    steps = 0
    while steps < max_steps:
        if cancelled is not None and cancelled():
            return finish(False, steps, "cancelled", f"cancelled by the caller after {steps} steps")
        if safety.stopped:
            return finish(False, steps, "emergency_stop", "the emergency stop is set")
        try:
            action = acting.act(obs)
        except OutOfCompetence as exc:
            return finish(False, steps, "out_of_competence", exc.message)
        except PolicyUnavailable as exc:  # e.g. a remote server that went away mid-run
            return finish(False, steps, "unavailable", exc.message)
        except Exception as exc:  # a policy's own bug must not take the server down
            return finish(False, steps, "policy_error", f"{type(exc).__name__}: {exc}")
        if action is None:
            ok = session.evaluate([subtask.predicate])[0].satisfied
            own = None if ok else policy.failure_reason
            return finish(ok, steps, None if ok else "policy_done_without_success",
                          "goal predicate holds" if ok else
                          f"the policy finished after {steps} steps but {subtask.predicate} does not hold"
                          + (f" ({name}: {own})" if own else ""))
        try:
            obs = session.step(action)
        except SimulationError as exc:
            return finish(False, steps, "simulation_error", exc.message)
        steps += 1
        stepped(obs)  # before anything renders or refreshes the simulator (policies.recording)
        obs = seen(obs)
        if progress is not None and (steps % progress_every == 0 or steps == max_steps):
            progress(steps, max_steps, f"{name}: step {steps}/{max_steps}")
        if stop_on_success and session.evaluate([subtask.predicate])[0].satisfied:
            if finish_steps <= 0:
                return finish(True, steps, None, "goal predicate holds")
            return finish_motion(steps)
    ok = session.evaluate([subtask.predicate])[0].satisfied
    return finish(ok, steps, None if ok else "timeout",
                  "goal predicate holds" if ok else f"step budget of {max_steps} ran out")
