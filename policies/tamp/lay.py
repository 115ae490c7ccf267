"""Grounding of ``lay-on``: a held tall object laid along a cradle (a wine rack's tilted shelf).

Stood upright on a tilted shelf a bottle topples off; it rests there only lying along the slope,
its base against the shelf's front lip. The object is held top-down near its top (the pick), so
laying it is a roll of the hand: about the horizontal axis that takes world up to the cradle's lay
axis, by the angle between them. Held by a 1 cm neck, the object turns with the hand only when the
fingers close *across* that roll axis (closing along it, the neck is an axle and the bottle hangs
plumb), so the wrist first turns the fingers square to it, high above everything. Then: roll in
place, re-perceive where the object's base is relative to the hand, carry it to above the bay
(higher and on the down-slope side), descend along the slope, open, slide the fingers off up the
object's axis, and turn the hand upright again.

Measured on lh07 (``/tmp`` probes, seeds 0-3, no perception noise): a 51 degree roll tilts the bottle
48.5 degrees in the hand; laid at either bay it settles at 59 degrees and LIBERO's On holds, in about
250 steps from the pick's start.
"""

from __future__ import annotations

from collections.abc import Callable, Generator

import numpy as np
from scipy.spatial.transform import Rotation

from policies import primitives as P
from policies.tamp.geometry import wrist_turn
from policies.tamp.problem import RegionRef

LAY_Z = 1.20  # grip-site height at which the wrist turns and the hand rolls (the object swings below it)
ABOVE = 0.06  # the pre-lay pose: this much higher and this much down-slope of the lay pose, m
SLIDE_OFF = 0.08  # after opening, the fingers slide this far up the object's axis, clear of its top
REST_TOLERANCE = 0.05  # the laid object's base within this of where it was set: it came to rest, m


def lay_geometry(ref: RegionRef) -> tuple[np.ndarray, Rotation]:
    """The cradle's lay axis in world coordinates and the hand's roll that takes world up onto it."""
    assert ref.spec.lay_axis is not None
    c, s = np.cos(ref.yaw), np.sin(ref.yaw)
    a = np.asarray(ref.spec.lay_axis, float)
    axis = np.array([c * a[0] - s * a[1], s * a[0] + c * a[1], a[2]])
    axis /= np.linalg.norm(axis)
    about = np.cross([0.0, 0.0, 1.0], axis)
    angle = float(np.arccos(np.clip(axis[2], -1.0, 1.0)))
    return axis, Rotation.from_rotvec(about / max(float(np.linalg.norm(about)), 1e-9) * angle)


def bay_positions(ref: RegionRef) -> list[np.ndarray]:
    """Where a laid object's base may go: the region's centre shifted along its x by each bay offset."""
    c, s = np.cos(ref.yaw), np.sin(ref.yaw)
    return [np.asarray(ref.centre, float) + np.array([c * u, s * u, 0.0]) for u in ref.spec.lay_bays]


def lay_motion(ctx: P.MotionContext, obj: str, ref: RegionRef, log: Callable[[str], None]
               ) -> Generator[np.ndarray, None, str | None]:
    """Lay the held ``obj`` in cradle ``ref``, saying what it does in ``log``. Returns None when the object
    came to rest where it was set, else why not (it is no longer perceived, or lies elsewhere)."""
    axis, roll = lay_geometry(ref)
    down_slope = -np.array([axis[0], axis[1], 0.0]) / max(float(np.hypot(axis[0], axis[1])), 1e-9)
    yield from P.lift_to(ctx, max(LAY_Z, float(ctx.eef.pos[2])))
    # Fingers closing along the slope's horizontal direction: square to the roll axis.
    heading = float(np.arctan2(-down_slope[1], -down_slope[0]))
    yaw = wrist_turn(ctx.obs.robot_state[:7], ctx.eef, heading - np.pi / 2, then=roll.as_rotvec())
    upright = P.top_down_pose(ctx.eef.pos, yaw)
    yield from P.move_to(ctx, upright, pos_tol=0.02, rot_tol=0.08, max_steps=120)
    rolled = (roll * upright.rotation).as_quat()
    yield from P.move_to(ctx, P.Pose(ctx.eef.pos, rolled), pos_tol=0.02, rot_tol=0.08, max_steps=150)
    seen = ctx.obs.perception.get(obj)
    if seen is None:
        return f"{obj} is no longer perceived after rolling the hand"
    in_hand = np.asarray(seen.position, float) - ctx.eef.pos  # the object's base from the grip site, rolled
    bays = bay_positions(ref)
    base = min(bays, key=lambda b: float(np.linalg.norm((b - in_hand)[:2] - ctx.eef.pos[:2])))
    at = base - in_hand
    log(f"lay {obj} in {ref.name}: base at {np.round(base, 3).tolist()}, hand {np.round(at, 3).tolist()}, "
        f"rolled {np.degrees(roll.magnitude()):.0f} deg, in-hand {np.round(in_hand, 3).tolist()}")
    yield from P.move_to(ctx, P.Pose(at + ABOVE * (np.array([0.0, 0.0, 1.0]) + down_slope), rolled),
                         pos_tol=0.01, rot_tol=0.08, max_steps=200)
    yield from P.move_to(ctx, P.Pose(at, rolled), pos_tol=0.006, rot_tol=0.08, max_steps=150, speed=0.5)
    yield from P.set_gripper(ctx, close=False, steps=15)
    yield from P.move_to(ctx, P.Pose(ctx.eef.pos + SLIDE_OFF * axis, rolled), pos_tol=0.01, max_steps=60)
    yield from P.move_to(ctx, P.top_down_pose(ctx.eef.pos + np.array([0.0, 0.0, 0.04]), yaw),
                         pos_tol=0.02, rot_tol=0.1, max_steps=120)
    now = ctx.obs.perception.get(obj)
    if now is None or float(np.linalg.norm(np.asarray(now.position, float) - base)) > REST_TOLERANCE:
        where = "not perceived" if now is None else f"at {np.round(now.position, 3).tolist()}"
        return f"{obj} did not come to rest in {ref.name} ({where}, set at {np.round(base, 3).tolist()})"
    return None
