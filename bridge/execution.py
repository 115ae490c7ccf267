"""Executing a bridge plan in a simulator session, and the handoff trajectory it leaves in memory.

Order of the motion, and why:

1. **Let go** when s* has the hand open and it is closed: never drag what the previous policy held.
2. **Back out** along the hand's approach axis (``retreat``, grip-site z): the bridge plans in robot-
   state space with no model of the scene's obstacles, and on lh01 the straight line from the drawer
   handle pushed the open drawer shut.
3. **Over, not through** (``lift``): when s* is more than ``min_lateral`` away in xy, rise to
   ``max(z + lift, z*)`` where the hand is, cross at that height and descend onto s*; nearer targets
   follow the plan's straight path. On lh01 the straight line from the open drawer's handle to
   TAMP's start states near the bowl crossed the drawer front at handle height and pushed the drawer
   shut (4/4 seeds, even with the hand open); tabletop fixtures are below the hand, not above it.
   The pose servo is the project's (``policies.primitives.move_through``); the hand is then set
   to s*'s state.
   A plan with ``needed = False`` (s_t already accepted by the next policy's region) moves nothing.
4. **Posture**: s* is a full robot state, joints included, and the next policy reads its joints (the
   learned policies' first 7 inputs). A grip-site servo alone leaves the arm's redundant (null-space)
   posture where the previous policy left it: on lh07 after TAMP the grip site reached s* within 1 mm
   while the 16-d state stayed 0.1–0.19 from memory (ε = 0.15). So during the bridge the OSC
   controller's null-space posture target is s*'s joints (robosuite's ``initial_joint``; that torque
   acts only in the task's null space, the hand's motion is unchanged), the pose is held until the
   joints settle (``settle_steps``, ``joint_tol``), and the controller's own posture target is put
   back before the next policy runs. Sessions without such a controller get the servo only.

Every action passes the project's safety filter (``policies.safety.SafetyFilter``: finite, step size,
workspace box, joint-limit guard, e-stop). The executed states become a
:class:`memory_store.records.TrajectoryRecord` flagged ``is_bridge`` so later handoffs can retrieve
it (paper §3.2.2, last paragraph).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bridge.targets import BridgePlan
from core.errors import Cancelled
from memory_store.records import NodeRecord, TrajectoryRecord
from policies.primitives import Motion, MotionContext, Pose, hold, move_through, set_gripper
from policies.safety import SafetyFilter
from sim.port import CONTROL_HZ
from sim.types import ROBOT_STATE_LAYOUT

_Q = slice(*ROBOT_STATE_LAYOUT["joint_pos"])
_P = slice(*ROBOT_STATE_LAYOUT["eef_pos"])
_R = slice(*ROBOT_STATE_LAYOUT["eef_quat"])
_G = slice(*ROBOT_STATE_LAYOUT["gripper"])
BRIDGE_POLICY = "memory_bridge"


@dataclass(kw_only=True)
class BridgeExecution:
    steps: int
    reached: bool  # grip site within pos_tol of the target and the hand in the target's open/closed state
    final_state: NDArray[np.float64]
    position_error: float
    record: TrajectoryRecord
    log: list[str]
    joint_error: float = float("nan")  # ‖q_final − q*‖ (rad)
    posture_controlled: bool = False


def _posture_controller(session: Any) -> Any | None:
    """The OSC controller of a robosuite-backed session, if it has a null-space posture target."""
    env = getattr(session, "_env", None)
    robots = getattr(env, "robots", None)
    ctrl = getattr(robots[0], "controller", None) if robots else None
    return ctrl if ctrl is not None and hasattr(ctrl, "initial_joint") else None


def _waypoints(plan: BridgePlan, n: int) -> list[Any]:

    idx = np.unique(np.linspace(0, len(plan.path) - 1, n + 1).round().astype(int))[1:]
    return [Pose(plan.path[i][_P].copy(), plan.path[i][_R] / np.linalg.norm(plan.path[i][_R])) for i in idx]


def _retreat_pose(state: NDArray[np.float64], distance: float) -> Any:
    """The grip site backed out along its own approach axis (site z) by ``distance``, same orientation.

    The bridge plans in robot-state space and has no model of the scene's obstacles, so a straight
    line from where the previous policy stopped can sweep through what it was working on: on lh01 the
    straight move from the drawer handle pushed the open drawer shut. Backing out the way the hand
    came in (up, for a top-down grasp; away from the handle, for a horizontal one) is what every
    grasp retreat does, and needs nothing but the hand's own pose.
    """
    from scipy.spatial.transform import Rotation


    quat = np.asarray(state[_R], dtype=float)
    quat = quat / max(float(np.linalg.norm(quat)), 1e-9)
    approach = Rotation.from_quat(quat).as_matrix()[:, 2]
    return Pose(np.asarray(state[_P], dtype=float) - distance * approach, quat)


def _transit(start: Any, plan: BridgePlan, n: int, lift: float, min_lateral: float) -> list[Any]:
    """Waypoints from ``start`` (the pose after the retreat) to s*: up, across, down when s* is more
    than ``min_lateral`` away in xy (see the module docstring, step 3), else the plan's straight path."""

    target = plan.target_state
    p_star = np.asarray(target[_P], dtype=float)
    q_star = np.asarray(target[_R], dtype=float) / max(float(np.linalg.norm(target[_R])), 1e-9)
    p0 = np.asarray(start.pos, dtype=float)
    if lift <= 0 or float(np.linalg.norm(p_star[:2] - p0[:2])) <= min_lateral:
        return _waypoints(plan, n)
    z = max(float(p0[2]) + lift, float(p_star[2]))
    return [Pose(np.array([p0[0], p0[1], z]), np.asarray(start.quat, dtype=float)),
            Pose(np.array([p_star[0], p_star[1], z]), q_star), Pose(p_star.copy(), q_star)]


def execute_plan(session: Any, plan: BridgePlan, *, instruction: str, from_policy: str = "", to_policy: str = "",
                 max_steps: int = 300, pos_tol: float = 0.012, n_waypoints: int = 3, record_images: bool = True,
                 posture: bool = True, settle_steps: int = 40, joint_tol: float = 0.05, retreat: float = 0.06,
                 lift: float = 0.08, min_lateral: float = 0.05,
                 progress: Callable[[float, float | None, str | None], None] | None = None,
                 cancelled: Callable[[], bool] | None = None,
                 safety: SafetyFilter | None = None) -> BridgeExecution:
    """Drive ``session`` (sim.port.SimSession) from its current state to ``plan.target_state``."""

    safety = safety or SafetyFilter()

    t0 = time.perf_counter()
    obs = session.observe(("agentview",) if record_images else ())
    ctx = MotionContext(obs)
    target = plan.target_state
    close = float(np.mean(np.abs(target[_G]))) < 0.02  # fingers nearly shut in the target state
    ctx.gripper = 1.0 if float(np.mean(np.abs(obs.robot_state[_G]))) < 0.02 else -1.0

    q_target = np.asarray(target[_Q], dtype=float)
    ctrl = _posture_controller(session) if posture else None
    saved_posture = None if ctrl is None else np.array(ctrl.initial_joint, dtype=float, copy=True)

    def motion() -> Motion:
        if not plan.needed:  # s_t is already accepted by the next policy's region: nothing to do
            ctx.log.append("no bridge needed: the current state is in the next policy's region, at or ahead "
                           "of its anchors")
            return True
        if not close and ctx.gripper > 0:  # s* has the hand open: let go first, never drag what is held
            ctx.log.append("released the hand before moving (the target state has it open)")
            yield from set_gripper(ctx, close=False)
        start = _retreat_pose(ctx.obs.robot_state, retreat) if retreat > 0 else ctx.eef
        waypoints = _transit(start, plan, n_waypoints, lift, min_lateral)
        if retreat > 0:
            waypoints = [start] + waypoints
        ok = yield from move_through(ctx, waypoints, final_tol=pos_tol,
                                     max_steps_each=max(20, max_steps // (len(waypoints) + 1)))
        if (ctx.gripper > 0) != close:
            yield from set_gripper(ctx, close=close)
        if ctrl is not None:  # hold s*'s pose while the null-space torque brings the joints to s*'s
            for _ in range(settle_steps):
                if float(np.linalg.norm(ctx.obs.robot_state[_Q] - q_target)) <= joint_tol:
                    break
                yield from hold(ctx, 1, waypoints[-1])
        return ok

    text = f"bridge to {to_policy}: {instruction}" if to_policy else f"bridge: {instruction}"
    nodes = [NodeRecord(text, obs.robot_state.copy(), obs.images.get("agentview"), 0.0, {"step": obs.step})]
    gen = motion()
    steps = 0
    if ctrl is not None:
        ctrl.initial_joint = q_target.copy()
    try:
        action = next(gen)  # a plan that needs no motion ends here (StopIteration)
        while steps < max_steps:
            if cancelled is not None and cancelled():
                raise Cancelled(f"bridge execution cancelled after {steps} steps")
            if safety.stopped:
                ctx.log.append("emergency stop: bridge halted")
                break
            obs = session.step(safety.filter(np.asarray(action, dtype=float), obs.robot_state))
            ctx.obs = obs
            steps += 1
            nodes.append(NodeRecord(text, obs.robot_state.copy(), None, steps / CONTROL_HZ,
                                    {"step": obs.step, "action": [float(a) for a in action]}))
            if progress is not None:
                progress(float(steps), float(max_steps), f"bridge step {steps}")
            action = gen.send(None)
    except StopIteration:
        pass
    finally:
        if ctrl is not None and saved_posture is not None:
            ctrl.initial_joint = saved_posture
    if record_images:
        final = session.observe(("agentview",))
        nodes[-1] = NodeRecord(text, final.robot_state.copy(), final.images.get("agentview"), nodes[-1].t,
                               nodes[-1].extra)
    final_state = nodes[-1].robot_state
    err = float(np.linalg.norm(final_state[_P] - target[_P]))
    grip_ok = (float(np.mean(np.abs(final_state[_G]))) < 0.02) == close
    reached = err <= max(pos_tol * 1.5, 0.015) and grip_ok
    record = TrajectoryRecord(
        policy=BRIDGE_POLICY, instruction=text, skill="bridge", nodes=nodes, success=reached,
        context={"from_policy": from_policy or "unknown", "to_policy": to_policy or "unknown",
                 "target_score": plan.target_score, "target_support_distance": plan.support_distance,
                 "estimator": plan.estimator},
        is_bridge=True, duration_s=time.perf_counter() - t0)
    joint_err = float(np.linalg.norm(final_state[_Q] - q_target))
    record.context["joint_error"] = joint_err
    return BridgeExecution(steps=steps, reached=reached, final_state=final_state, position_error=err,
                           record=record, log=list(ctx.log), joint_error=joint_err,
                           posture_controlled=ctrl is not None)
