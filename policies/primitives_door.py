"""Motion primitive for hinged doors (LIBERO's microwave): push the door round its hinge.

Kept apart from :mod:`policies.primitives` (which holds the point-to-point, grasp, drawer and knob
motions) so each module stays small. Same conventions: a generator yielding 7-d OSC_POSE actions,
reading the robot's state from a shared :class:`~policies.primitives.MotionContext`.

Why pushing and not grasping: a vertical handle bar would need the hand turned so the fingers
separate horizontally around it, and an arc pulled through the fingers' friction; a closed hand
standing on the door's far side and swept along the arc about the hinge moves the door without any
grasp to slip. The hand stays top-down and turns with the door (its long axis parallel to the door
plate), so the palm's 21 cm span never crosses the plate.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from policies.primitives import Motion, MotionContext, Pose, lift_to, move_to, set_gripper, top_down_quat


def _flat(v: np.ndarray) -> np.ndarray:
    w = np.array([v[0], v[1], 0.0])
    n = float(np.linalg.norm(w))
    return w / n if n > 1e-9 else w


def door_yaw(radial: np.ndarray, current_quat: np.ndarray) -> float:
    """Yaw of a top-down hand whose long axis (site x) lies along ``radial``, the one of the two
    (the hand is symmetric) nearer the current hand, so the wrist turns the least."""
    base = float(np.arctan2(radial[1], radial[0])) - np.pi / 2  # top_down_quat(0) has site x along +y
    cur_x = Rotation.from_quat(current_quat).as_matrix()[:, 0]
    cur = float(np.arctan2(cur_x[1], cur_x[0])) - np.pi / 2
    best = min((base, base + np.pi), key=lambda y: abs(np.angle(np.exp(1j * (y - cur)))))
    return float(np.angle(np.exp(1j * best)))


def swing_door(ctx: MotionContext, axis_point: Sequence[float] | np.ndarray,
               axis: Sequence[float] | np.ndarray, contact: Sequence[float] | np.ndarray,
               push_dir: Sequence[float] | np.ndarray, angle: float, *, clear_z: float,
               standoff: float = 0.04, step: float = 0.08, speed: float = 0.6) -> Motion:
    """Push a hinged door through ``angle`` rad about ``axis`` (through ``axis_point``).

    ``contact`` is where the closed fingertips touch the door (world), ``push_dir`` the horizontal
    direction that point moves at the start of the swing (the tangent of the arc). The hand comes
    down at ``clear_z`` (above the door's top) ``standoff`` m behind the contact, descends to the
    contact's height, then follows the arc in ``step``-rad increments, turning with the door.
    Returns True when the whole arc was followed within tolerance.
    """
    a = np.asarray(axis_point, float)
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    c = np.asarray(contact, float)
    d = _flat(np.asarray(push_dir, float))
    yield from set_gripper(ctx, close=True, steps=6)
    start_pos = c - d * standoff
    radial = _flat(c - a)
    quat = top_down_quat(door_yaw(radial, ctx.eef.quat))
    if ctx.eef.pos[2] < clear_z - 0.02:
        yield from lift_to(ctx, clear_z)
    yield from move_to(ctx, Pose(np.array([start_pos[0], start_pos[1], clear_z]), quat), pos_tol=0.015,
                       rot_tol=0.12, max_steps=150)
    start = Pose(start_pos, quat)
    yield from move_to(ctx, start, pos_tol=0.01, rot_tol=0.1, max_steps=80, speed=0.5)
    # Onto the door, then round the arc of the contact point itself (an arc through the stand-off
    # point would lead the door by its angle, atan(standoff / radius), and stop that far short).
    yield from move_to(ctx, Pose(c, quat), pos_tol=0.006, rot_tol=0.1, max_steps=40, speed=0.5)
    n = max(1, int(np.ceil(abs(angle) / step)))
    ok = True
    for i in range(1, n + 1):
        r = Rotation.from_rotvec(k * angle * i / n)
        target = Pose(a + r.apply(c - a), (r * start.rotation).as_quat())
        # Tolerance below one increment's travel, or the loop runs ahead of a hand that lags the door.
        last = i == n
        ok = (yield from move_to(ctx, target, pos_tol=0.005 if last else 0.006, rot_tol=0.1,
                                 max_steps=40 if last else 15, speed=speed)) and ok
    # Straight up along the door's face: backing off sideways dragged a closed door 0.09 rad open.
    yield from lift_to(ctx, clear_z + 0.03)
    return ok
