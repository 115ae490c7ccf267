"""S_plan and C_motion for the Memory Bridge: which states the motion planner can reach, at what cost.

The bridge's target must lie in R_conf ∩ S_plan (paper §3.2.2). S_plan is pluggable: any callable
``(states (n, d)) -> (n,) array of reason strings, "" = feasible``. The default,
:class:`PandaFeasibility`, works on the robot-state vector alone (sim.types.ROBOT_STATE_LAYOUT):
the Panda's joint limits (with a margin), a reach sphere around the shoulder (a necessary condition
for IK to exist), a workspace box for the end effector and a minimum clearance above the table.
Path feasibility (:func:`path_rejection`) applies the same check to states interpolated between
s_t and the target, so a scene-aware checker (obstacles, collisions) plugs in at the same seam.

C_motion is pluggable too: ``(s_t (d,), states (n, d)) -> (n,) costs >= 0``; the default is a
weighted joint-space Euclidean distance.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim.types import ROBOT_STATE_LAYOUT

FeasibilityCheck = Callable[[NDArray[np.float64]], NDArray[np.object_]]
MotionCost = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]

_Q = slice(*ROBOT_STATE_LAYOUT["joint_pos"])
_P = slice(*ROBOT_STATE_LAYOUT["eef_pos"])
_R = slice(*ROBOT_STATE_LAYOUT["eef_quat"])
_G = slice(*ROBOT_STATE_LAYOUT["gripper"])

# Franka Emika Panda joint limits (rad), from the robot's datasheet.
PANDA_Q_MIN = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
PANDA_Q_MAX = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
PANDA_REACH = 0.855  # m, shoulder to flange at full stretch
PANDA_SHOULDER_HEIGHT = 0.333  # m above the base
GRIPPER_MAX = 0.04  # m, one finger fully open


@dataclass(frozen=True)
class PandaFeasibility:
    """Default S_plan membership test for a Panda in a LIBERO scene (world frame, metres).

    Defaults follow the LIBERO tabletop: base at (−0.66, 0, 0.912), table surface at z ≈ 0.90.
    Reason codes, first failing wins: joint_limits, gripper_range, reach, workspace, table_clearance.
    """

    base: tuple[float, float, float] = (-0.66, 0.0, 0.912)
    table_z: float = 0.90
    clearance: float = 0.02
    joint_margin: float = 0.05
    workspace_min: tuple[float, float, float] = (-0.55, -0.50, 0.0)  # z floor comes from table + clearance
    workspace_max: tuple[float, float, float] = (0.35, 0.50, 1.50)

    def __call__(self, states: NDArray[np.float64]) -> NDArray[np.object_]:
        s = np.atleast_2d(np.asarray(states, dtype=float))
        out = np.full(len(s), "", dtype=object)
        q, p, g = s[:, _Q], s[:, _P], s[:, _G]
        lo, hi = PANDA_Q_MIN + self.joint_margin, PANDA_Q_MAX - self.joint_margin
        checks = (
            ("joint_limits", np.any((q < lo) | (q > hi), axis=1)),
            # Finger joints are signed (robosuite: +0.04 / −0.04 when open); their magnitude is the travel.
            ("gripper_range", np.any(np.abs(g) > GRIPPER_MAX + 0.002, axis=1)),
            ("reach", np.linalg.norm(p - (np.array(self.base) + [0, 0, PANDA_SHOULDER_HEIGHT]), axis=1)
             > PANDA_REACH),
            ("workspace", np.any((p < self.workspace_min) | (p > self.workspace_max), axis=1)),
            ("table_clearance", p[:, 2] < self.table_z + self.clearance),
        )
        for reason, bad in checks:
            out[(out == "") & bad] = reason
        return out


def path_rejection(s_from: NDArray[np.float64], s_to: NDArray[np.float64], check: FeasibilityCheck, n: int = 12) -> str:
    """'' if every state interpolated from ``s_from`` (excluded) to ``s_to`` passes ``check``.

    Interpolation is linear in every component with the quaternion renormalized (sign-aligned), the
    shape of an end-effector straight-line move. The start is excluded: a robot that is already
    somewhere odd (that is why it needs a bridge) may still leave it.
    """
    a = np.asarray(s_from, dtype=float)
    b = np.asarray(s_to, dtype=float).copy()
    if float(a[_R] @ b[_R]) < 0:
        b[_R] = -b[_R]
    ts = np.linspace(0.0, 1.0, n + 1)[1:, None]
    path = a + ts * (b - a)
    norm = np.linalg.norm(path[:, _R], axis=1, keepdims=True)
    path[:, _R] = path[:, _R] / np.maximum(norm, 1e-9)
    reasons = check(path)
    bad = [r for r in reasons if r]
    return f"path:{bad[0]}" if bad else ""


@dataclass(frozen=True)
class JointSpaceCost:
    """C_motion(s_t, s) = sqrt(Σ_k w_k (q_t,k − q_k)²) over the 7 joints (radians)."""

    weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)

    def __call__(self, s_t: NDArray[np.float64], states: NDArray[np.float64]) -> NDArray[np.float64]:
        w = np.asarray(self.weights, dtype=float)
        d = np.atleast_2d(states)[:, _Q] - np.asarray(s_t)[_Q]
        cost: NDArray[np.float64] = np.sqrt((w * d * d).sum(axis=1))
        return cost
