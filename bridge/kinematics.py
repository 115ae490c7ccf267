"""Panda forward kinematics for the Memory Bridge's candidates, calibrated on the memory itself.

A robot state s = (q, p, quat, fingers) is redundant: the grip-site pose (p, quat) is a function of
the joints q. Sampling candidates by perturbing every component independently (what the bridge did
first) produces states no robot can be in — measured on lh07, the executed state then missed the
"supported" target by 0.2–0.4 in the 16-d metric (ε = 0.15), the joints carrying the gap, while
real memory states were reached to 0.05. So candidates are sampled in joint space and their pose is
recomputed here.

The chain is the Panda's published modified Denavit–Hartenberg table (Franka Emika's datasheet)
up to the flange. What the table does not fix — where the robot base stands in the world and where
the grip site sits on the hand (position and rotation, the "frame trap" of FACTS.md) — is fitted by
least squares on the states in memory, which carry both q and the measured pose:
p = b + R_7(q)·t + p_7(q) is linear in (b, t), and R_tool is the mean of R_7(q)ᵀ·R_site projected
onto SO(3) (the base is taken unrotated, as in every LIBERO scene). The fit reports its residuals;
the bridge uses the model only when they are small (:attr:`PandaKinematics.ok`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim.types import ROBOT_STATE_LAYOUT

_Q = slice(*ROBOT_STATE_LAYOUT["joint_pos"])
_P = slice(*ROBOT_STATE_LAYOUT["eef_pos"])
_R = slice(*ROBOT_STATE_LAYOUT["eef_quat"])

# (a, d, alpha) per joint, modified DH (Craig), then the flange (d = 0.107).
_DH = np.array([
    [0.0, 0.333, 0.0],
    [0.0, 0.0, -np.pi / 2],
    [0.0, 0.316, np.pi / 2],
    [0.0825, 0.0, np.pi / 2],
    [-0.0825, 0.384, -np.pi / 2],
    [0.0, 0.0, np.pi / 2],
    [0.088, 0.0, np.pi / 2],
])
_FLANGE_D = 0.107
MAX_POS_RESIDUAL = 0.005  # m: above this the calibration is not trusted
MAX_ROT_RESIDUAL = 0.05  # rad


def flange_frames(q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rotation (n, 3, 3) and position (n, 3) of the flange in the robot base frame, vectorized."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    n = len(q)
    rot = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    pos = np.zeros((n, 3))
    for k, (a, d, alpha) in enumerate(_DH):
        ca, sa = np.cos(alpha), np.sin(alpha)
        ct, st = np.cos(q[:, k]), np.sin(q[:, k])
        # T_k = RotX(alpha) TransX(a) RotZ(theta) TransZ(d)
        local = np.zeros((n, 3, 3))
        local[:, 0, 0], local[:, 0, 1] = ct, -st
        local[:, 1, 0], local[:, 1, 1], local[:, 1, 2] = st * ca, ct * ca, -sa
        local[:, 2, 0], local[:, 2, 1], local[:, 2, 2] = st * sa, ct * sa, ca
        offset = np.stack([np.full(n, a), -sa * d * np.ones(n), ca * d * np.ones(n)], axis=1)
        pos = pos + np.einsum("nij,nj->ni", rot, offset)
        rot = rot @ local
    pos = pos + rot[:, :, 2] * _FLANGE_D
    return rot, pos


def _quat_xyzw_to_mat(q: NDArray[np.float64]) -> NDArray[np.float64]:
    from scipy.spatial.transform import Rotation

    mat: NDArray[np.float64] = Rotation.from_quat(np.asarray(q, dtype=float)).as_matrix()
    return mat


def _mat_to_quat_xyzw(m: NDArray[np.float64]) -> NDArray[np.float64]:
    from scipy.spatial.transform import Rotation

    quat: NDArray[np.float64] = Rotation.from_matrix(m).as_quat()
    return quat


@dataclass(frozen=True)
class PandaKinematics:
    """Grip-site pose from joints: the DH chain plus the base offset and tool transform fitted here."""

    base: NDArray[np.float64]  # (3,) world position of the base frame
    tool_pos: NDArray[np.float64]  # (3,) grip site in the flange frame
    tool_rot: NDArray[np.float64]  # (3, 3) grip-site rotation in the flange frame
    pos_residual: float  # max |p_fit − p| over the calibration states, m
    rot_residual: float  # max rotation angle between fitted and measured orientation, rad

    @property
    def ok(self) -> bool:
        return self.pos_residual <= MAX_POS_RESIDUAL and self.rot_residual <= MAX_ROT_RESIDUAL

    @staticmethod
    def fit(states: NDArray[np.float64]) -> PandaKinematics:
        """Calibrate on (n, 16) robot states that carry both joints and the measured pose."""
        s = np.atleast_2d(np.asarray(states, dtype=float))
        rot, pos = flange_frames(s[:, _Q])
        n = len(s)
        a = np.concatenate([np.broadcast_to(np.eye(3), (n, 3, 3)), rot], axis=2).reshape(3 * n, 6)
        y = (s[:, _P] - pos).reshape(3 * n)
        sol, *_ = np.linalg.lstsq(a, y, rcond=None)
        base, tool_pos = sol[:3], sol[3:]
        measured = _quat_xyzw_to_mat(s[:, _R] / np.linalg.norm(s[:, _R], axis=1, keepdims=True))
        mean = np.einsum("nji,njk->ik", rot, measured) / n  # mean of R_7ᵀ R_site
        u, _, vt = np.linalg.svd(mean)
        tool_rot = u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt
        model = PandaKinematics(base, tool_pos, tool_rot, 0.0, 0.0)
        p_fit, r_fit = model.pose(s[:, _Q])
        pos_res = float(np.abs(p_fit - s[:, _P]).max())
        cos = (np.einsum("nij,nij->n", r_fit, measured) - 1.0) / 2.0
        rot_res = float(np.arccos(np.clip(cos, -1.0, 1.0)).max())
        return PandaKinematics(base, tool_pos, tool_rot, pos_res, rot_res)

    def pose(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World grip-site positions (n, 3) and rotation matrices (n, 3, 3) for joints (n, 7)."""
        rot, pos = flange_frames(q)
        return self.base + pos + np.einsum("nij,j->ni", rot, self.tool_pos), rot @ self.tool_rot

    def complete(self, states: NDArray[np.float64], quat_ref: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Replace the pose block of ``states`` by the pose their joints give (quaternion sign
        aligned with ``quat_ref`` when given, as the distribution expresses quaternions)."""
        s = np.array(np.atleast_2d(states), dtype=float)
        p, r = self.pose(s[:, _Q])
        quat = _mat_to_quat_xyzw(r)
        if quat_ref is not None:
            quat[quat @ quat_ref < 0] *= -1.0
        s[:, _P], s[:, _R] = p, quat
        return s
