"""Run one policy on one subtask in a session: competence check, reset, safe stepping, outcome.

    rollout = run_policy(session, policy, subtask, max_steps=400, record_images_every=10)
    rollout.success, rollout.steps, rollout.failure_reason, rollout.trajectory

Success comes only from the simulator's goal predicate (``session.evaluate([subtask.predicate])``),
checked after every step. Every action passes the safety filter. The rollout is recorded as
``memory_store.records.TrajectoryRecord`` nodes (instruction, robot state, an image every k steps
rendered on demand at a small size, time) so the memory store can take it as is.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Literal, get_args

import numpy as np

from core.errors import NotFound, OutOfCompetence, PolicyUnavailable, SimulationError
from memory_store.records import NodeRecord, TrajectoryRecord
from policies.port import Policy
from policies.safety import SafetyFilter
from sim.port import SimSession
from sim.subtasks import Subtask
from sim.types import Observation

FailureReason = Literal["timeout", "out_of_competence", "unavailable", "policy_done_without_success", "cancelled",
                        "emergency_stop", "policy_error", "simulation_error"]
FAILURE_REASONS: tuple[FailureReason, ...] = get_args(FailureReason)
IMAGE_CAMERA = "agentview"
IMAGE_SIZE = 64

ProgressFn = Callable[[int, int, str], None]


@dataclass
class Rollout:
    """The outcome of one policy run. ``failure_reason`` is None on success, else one of FAILURE_REASONS."""

    policy: str
    subtask: Subtask
    success: bool
    steps: int
    failure_reason: str | None
    message: str
    terminal_robot_state: np.ndarray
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


def _blockers(exc: Exception) -> list[list[str]]:
    return [[str(x) for x in f] for f in (getattr(exc, "details", {}) or {}).get("blocked_by", [])]


def _context(session: SimSession, subtask: Subtask) -> dict[str, Any]:
    task = getattr(session, "task", None)
    pert = getattr(session, "perturbation", None)
    objects = [o for o in (subtask.obj, subtask.target) if o]
    return {
        "scene": getattr(task, "name", "unknown"),
        "suite": getattr(task, "suite", "unknown"),
        "objects": objects,
        "perturbation": pert.category if pert is not None else "none",
        "seed": getattr(session, "seed", None),
    }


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
    ``finish_steps`` attribute.
    """
    if max_steps < 1:
        raise ValueError("max_steps must be >= 1")
    safety = safety or SafetyFilter()
    instruction = subtask.instruction or subtask.predicate
    name = getattr(policy, "name", type(policy).__name__)
    t0 = time.monotonic()
    nodes: list[NodeRecord] = []
    obs = session.observe()

    def node(o: Observation, step: int, action: np.ndarray | None) -> None:
        if not record:
            return
        image = None
        if record_images_every and step % record_images_every == 0:
            image = session.observe(cameras=(IMAGE_CAMERA,), size=IMAGE_SIZE).images.get(IMAGE_CAMERA)
        extra: dict[str, Any] = {"step": step}
        if step == 0 and subtask.obj in o.perception:
            # where the moved object was perceived at the start: what grasp learning from this rollout needs
            extra["obj_pos"] = [round(float(v), 5) for v in o.perception[subtask.obj].position]
            extra["obj_quat"] = [round(float(v), 5) for v in o.perception[subtask.obj].quaternion]  # x y z w
        if action is not None:
            extra["action"] = [round(float(v), 5) for v in action]
        nodes.append(NodeRecord(instruction=instruction, robot_state=np.asarray(o.robot_state, float).copy(),
                                image=image, t=time.monotonic() - t0, extra=extra))

    def finish(success: bool, steps: int, reason: str | None, message: str) -> Rollout:
        traj = None
        if record and nodes:
            traj = TrajectoryRecord(policy=name, instruction=instruction, skill=subtask.skill, nodes=nodes,
                                    success=success, context=_context(session, subtask),
                                    duration_s=time.monotonic() - t0)
        log = list(getattr(getattr(policy, "ctx", None), "log", []) or [])
        return Rollout(name, subtask, success, steps, reason, message,
                       np.asarray(session.observe().robot_state, float).copy(), safety.report.clipped,
                       safety.report.to_dict(), time.monotonic() - t0, traj, log)

    def _finish_motion(steps: int) -> Rollout:
        nonlocal obs
        reached_at = steps
        # a policy whose motion ends by itself may ask for a longer wrap-up (policies/tamp/policy.py)
        for _ in range(max(finish_steps, int(getattr(policy, "finish_steps", 0)))):
            if safety.stopped or (cancelled is not None and cancelled()):
                break
            try:
                action = policy.act(obs)
            except Exception:  # the goal was reached; a failing wrap-up must not hide that
                break
            if action is None:
                break
            safe = safety.filter(action, obs.robot_state)
            try:
                obs = session.step(safe)
            except SimulationError:
                break
            steps += 1
            node(obs, steps, safe)
        ok = session.evaluate([subtask.predicate])[0].satisfied
        if ok:
            return finish(True, steps, None, f"goal predicate holds (reached at step {reached_at}, then "
                                             f"{steps - reached_at} steps to release and retreat)")
        return finish(False, steps, "policy_done_without_success",
                      f"the goal held at step {reached_at} but no longer after the policy's release")

    cameras = tuple(getattr(policy, "cameras", ()) or ())
    image_size = int(getattr(policy, "image_size", 128) or 128)

    def seen(o: Observation) -> Observation:
        """Render what this policy reads: image policies get their cameras each step, others none."""
        return session.observe(cameras=cameras, size=image_size) if cameras else o

    if _already_holds(session, subtask):
        # nothing to do (a redo of a subtask whose effect came back by itself, a goal reached earlier):
        # no policy is asked, no step taken
        return Rollout(name, subtask, True, 0, None, f"{subtask.predicate} already held before the policy acted: "
                       "nothing done", np.asarray(obs.robot_state, float).copy(), 0, safety.report.to_dict(),
                       time.monotonic() - t0, None)
    obs = seen(obs)
    bind_map = getattr(policy, "bind_scene_map", None)  # a planner that places things in named table zones
    places = getattr(session, "region_positions", None)
    if callable(bind_map) and callable(places):
        bind_map(places())
    try:
        policy.check(subtask, obs)
    except (OutOfCompetence, PolicyUnavailable) as exc:
        reason = "unavailable" if isinstance(exc, PolicyUnavailable) else "out_of_competence"
        return Rollout(name, subtask, False, 0, reason, exc.message,
                       np.asarray(obs.robot_state, float).copy(), 0, safety.report.to_dict(),
                       time.monotonic() - t0, None, blocked_by=_blockers(exc))
    try:
        policy.reset(subtask, obs)
    except OutOfCompetence as exc:
        return replace(finish(False, 0, "out_of_competence", exc.message), blocked_by=_blockers(exc))
    except PolicyUnavailable as exc:
        return finish(False, 0, "unavailable", exc.message)
    node(obs, 0, None)
    steps = 0
    while steps < max_steps:
        if cancelled is not None and cancelled():
            return finish(False, steps, "cancelled", f"cancelled by the caller after {steps} steps")
        if safety.stopped:
            return finish(False, steps, "emergency_stop", "the emergency stop is set")
        try:
            action = policy.act(obs)
        except OutOfCompetence as exc:
            return finish(False, steps, "out_of_competence", exc.message)
        except PolicyUnavailable as exc:  # e.g. a remote server that went away mid-run
            return finish(False, steps, "unavailable", exc.message)
        except Exception as exc:  # a policy's own bug must not take the server down
            return finish(False, steps, "policy_error", f"{type(exc).__name__}: {exc}")
        if action is None:
            ok = session.evaluate([subtask.predicate])[0].satisfied
            own = None if ok else getattr(policy, "failure_reason", None)  # e.g. TAMP: which step failed, and how
            return finish(ok, steps, None if ok else "policy_done_without_success",
                          "goal predicate holds" if ok else
                          f"the policy finished after {steps} steps but {subtask.predicate} does not hold"
                          + (f" ({name}: {own})" if own else ""))
        safe = safety.filter(action, obs.robot_state)
        try:
            obs = session.step(safe)
        except SimulationError as exc:
            return finish(False, steps, "simulation_error", exc.message)
        steps += 1
        node(obs, steps, safe)
        obs = seen(obs)
        if progress is not None and (steps % progress_every == 0 or steps == max_steps):
            progress(steps, max_steps, f"{name}: step {steps}/{max_steps}")
        if stop_on_success and session.evaluate([subtask.predicate])[0].satisfied:
            if finish_steps <= 0:
                return finish(True, steps, None, "goal predicate holds")
            return _finish_motion(steps)
    ok = session.evaluate([subtask.predicate])[0].satisfied
    return finish(ok, steps, None if ok else "timeout",
                  "goal predicate holds" if ok else f"step budget of {max_steps} ran out")
