"""The safety filter every action passes before it reaches the simulator.

Checks, in order, on an OSC_POSE delta action (sim.port) and the observation it will act on:

1. **finite** — a NaN/inf action becomes a hold (zeros, gripper kept);
2. **maximum step** — translation and rotation parts clipped to a norm (action units);
3. **workspace box** — the controller's next goal (current grip site + scaled delta) is kept
   inside an axis-aligned box; from outside the box only motion back toward it is allowed;
4. **joint-limit guard** — the joint motion the Cartesian delta implies (analytic Panda Jacobian,
   damped least squares) is predicted; a joint inside the margin of a limit may not move further
   toward it, so the whole motion part is scaled down until none does;
5. **emergency stop** — while the flag is set, every action becomes a hold and ``stopped`` is true
   (the runner ends the rollout with reason ``emergency_stop``).

Each modified action is counted by reason, so outcomes can report how often a policy was clipped.
:class:`SafePolicy` wraps a policy so that every action it returns has passed the filter, checked
against the observation the action was chosen on.
"""

from __future__ import annotations

import threading
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from core import phases
from policies.port import Policy, PolicyWrapper
from sim.port import ACTION_DIM
from sim.types import ROBOT_STATE_LAYOUT, Observation

POS_SCALE = 0.05  # m per action unit (OSC_POSE)
ROT_SCALE = 0.5  # rad per action unit

# Franka Panda joint limits (rad), as in robosuite's model.
PANDA_JOINT_LO = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
PANDA_JOINT_HI = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])

# Craig (modified) DH parameters of the Panda: a_{i-1}, d_i, alpha_{i-1}.
_DH_A = np.array([0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088])
_DH_D = np.array([0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0])
_DH_ALPHA = np.array([0.0, -np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, np.pi / 2])
# Joint-7 frame to the grip site along its axis (m): fitted against MuJoCo's mj_jacSite (within 4 mm/rad).
FLANGE_TO_GRIP_SITE = 0.20

# A global emergency stop: the `emergency_stop` tool (or a person) sets it; every filter honours it.
EMERGENCY_STOP = threading.Event()


def joint_motion(J: np.ndarray, twist: np.ndarray, damping: float = 1e-3) -> np.ndarray:
    """The joint motion (7,) that a grip-site twist (6,: linear, angular) implies, by damped least squares
    on the Jacobian ``J`` (6, 7): what the guard below and the TAMP wrist choices predict with."""
    return J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), np.asarray(twist, float))


def panda_jacobian(q: np.ndarray, tool: float = FLANGE_TO_GRIP_SITE) -> np.ndarray:
    """6x7 geometric Jacobian (linear; angular) of a point ``tool`` m past joint 7 along its axis,
    in the robot base frame. The robosuite Panda base is not rotated w.r.t. the world, so this is
    also the world-frame Jacobian."""
    T = np.eye(4)
    origins, axes = [], []
    for i in range(7):
        ca, sa = np.cos(_DH_ALPHA[i]), np.sin(_DH_ALPHA[i])
        ct, st = np.cos(q[i]), np.sin(q[i])
        A = np.array([[ct, -st, 0, _DH_A[i]],
                      [st * ca, ct * ca, -sa, -sa * _DH_D[i]],
                      [st * sa, ct * sa, ca, ca * _DH_D[i]],
                      [0, 0, 0, 1]])
        T = T @ A
        origins.append(T[:3, 3].copy())
        axes.append(T[:3, 2].copy())
    tip = T[:3, 3] + T[:3, 2] * tool
    J = np.zeros((6, 7))
    for i in range(7):
        J[:3, i] = np.cross(axes[i], tip - origins[i])
        J[3:, i] = axes[i]
    return J


@dataclass(frozen=True)
class SafetyLimits:
    """Limits of the filter. The default box covers a LIBERO table (top at z ~0.9) in front of the
    robot (base at x=-0.66): the grip site may go down to 5 mm above the table top."""

    workspace_lo: tuple[float, float, float] = (-0.50, -0.45, 0.905)
    workspace_hi: tuple[float, float, float] = (0.35, 0.45, 1.45)
    max_translation: float = 1.0  # action units (1.0 = 5 cm goal offset)
    max_rotation: float = 1.0  # action units (1.0 = 0.5 rad)
    joint_margin: float = 0.05  # rad from a joint limit where the guard starts acting


@dataclass
class SafetyReport:
    actions: int = 0
    clipped: int = 0
    by_reason: Counter[str] = field(default_factory=Counter)

    def to_dict(self) -> dict[str, object]:
        return {"actions": self.actions, "clipped": self.clipped, "by_reason": dict(self.by_reason)}


class SafetyFilter:
    """Stateful filter: ``filter(action, robot_state) -> safe action``; counts what it changed."""

    def __init__(self, limits: SafetyLimits | None = None, *, estop: threading.Event | None = None):
        self.limits = limits or SafetyLimits()
        self.estop = estop if estop is not None else EMERGENCY_STOP
        self.report = SafetyReport()
        self._lo = np.array(self.limits.workspace_lo, float)
        self._hi = np.array(self.limits.workspace_hi, float)

    @property
    def stopped(self) -> bool:
        return self.estop.is_set()

    def filter(self, action: np.ndarray, robot_state: np.ndarray) -> np.ndarray:
        with phases.timed("safety"):
            return self._filter(action, robot_state)

    def _filter(self, action: np.ndarray, robot_state: np.ndarray) -> np.ndarray:
        a = np.asarray(action, dtype=float).reshape(-1).copy()
        self.report.actions += 1
        reasons: list[str] = []
        if a.shape != (ACTION_DIM,):
            raise ValueError(f"an action has {ACTION_DIM} components, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            grip = a[6] if np.isfinite(a[6]) else 0.0
            a = np.zeros(ACTION_DIM)
            a[6] = grip
            reasons.append("non_finite")
        if self.stopped:
            a[:6] = 0.0
            reasons.append("emergency_stop")
        g = float(np.clip(a[6], -1.0, 1.0))
        if g != a[6]:
            reasons.append("gripper_range")
            a[6] = g
        for sl, cap, why in ((slice(0, 3), self.limits.max_translation, "max_step"),
                             (slice(3, 6), self.limits.max_rotation, "max_step")):
            n = float(np.linalg.norm(a[sl]))
            if n > cap:
                a[sl] *= cap / n
                if why not in reasons:
                    reasons.append(why)
        a, ws = self._workspace(a, robot_state)
        if ws:
            reasons.append("workspace")
        a, jl = self._joint_guard(a, robot_state)
        if jl:
            reasons.append("joint_limit")
        if reasons:
            self.report.clipped += 1
            self.report.by_reason.update(reasons)
        return a

    def _workspace(self, a: np.ndarray, robot_state: np.ndarray) -> tuple[np.ndarray, bool]:
        p0, p1 = ROBOT_STATE_LAYOUT["eef_pos"]
        eef = np.asarray(robot_state[p0:p1], float)
        goal = eef + a[:3] * POS_SCALE
        # Inside the box: clip the goal to it. Outside: allow only motion that does not go further out.
        lo = np.minimum(self._lo, eef)
        hi = np.maximum(self._hi, eef)
        clipped = np.clip(goal, lo, hi)
        if np.allclose(clipped, goal, atol=1e-12):
            return a, False
        a = a.copy()
        a[:3] = (clipped - eef) / POS_SCALE
        return a, True

    def _joint_guard(self, a: np.ndarray, robot_state: np.ndarray) -> tuple[np.ndarray, bool]:
        j0, j1 = ROBOT_STATE_LAYOUT["joint_pos"]
        q = np.asarray(robot_state[j0:j1], float)
        m = self.limits.joint_margin
        near_lo = q < PANDA_JOINT_LO + m
        near_hi = q > PANDA_JOINT_HI - m
        if not (near_lo.any() or near_hi.any()) or not np.any(a[:6]):
            return a, False
        J = panda_jacobian(q)
        twist = np.concatenate([a[:3] * POS_SCALE, a[3:6] * ROT_SCALE])
        dq = joint_motion(J, twist, damping=1e-2)
        bad = (near_lo & (dq < 0)) | (near_hi & (dq > 0))
        if not bad.any():
            return a, False
        # Room left to each offending limit (zero or negative when already inside the margin).
        room = np.where(near_lo, q - PANDA_JOINT_LO, PANDA_JOINT_HI - q)
        scale = 1.0
        for i in np.flatnonzero(bad):
            scale = min(scale, max(0.0, (room[i] - m / 2) / abs(dq[i])) if abs(dq[i]) > 1e-9 else 1.0)
        if scale >= 1.0:
            return a, False
        a = a.copy()
        a[:6] *= scale
        return a, True


class SafePolicy(PolicyWrapper):
    """A policy whose every action has passed ``safety`` (``stopped`` and ``report`` are the filter's)."""

    def __init__(self, inner: Policy, safety: SafetyFilter) -> None:
        super().__init__(inner)
        self.safety = safety

    def act(self, obs: Observation) -> NDArray[np.float64] | None:
        with phases.timed("policy"):
            action = self.inner.act(obs)
        return None if action is None else self.safety.filter(action, obs.robot_state)
