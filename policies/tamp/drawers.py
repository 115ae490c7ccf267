"""Pushing a drawer shut, from the fixture's perceived pose and its model (the grounding of push-shut).

Where the front is comes from the model, not from a detector: the drawer's region is placed by the
fixture's perceived pose and the perceived joint value (its centre moves with the slide); the handle
stands at the fixture body's front face along the opening direction, at the region's lateral place,
``front_height`` over the drawer's floor, and moves out with the slide. The hand, closed, comes to a
stand-off before the handle and pushes inward until perception reads the joint shut.

How the hand is held (measured on libero_goal's wooden and libero_10's white cabinet, dev states 0-1,
each drawer pulled fully out; roboharness_lh's lh05): for a front well above the table, top-down with the
fingers across the push and leaning PUSH_TILT so the fingertips lead — upright, the palm, 3 cm ahead of
the fingertips, meets the cabinet's front (or the drawer above) 1 cm before the drawer is in (middle
drawer: -0.011 m, not closed); leaning 0.5 rad, the wrist ran into its limits near the robot's base
(lh05's cabinet, 22 cm nearer it: 0 of 3); pointing into the drawer (the expert's handle hand) ran the
wrist into its limits from a top-down start (141 of 205 actions clipped; the privileged expert's own
close fails the same way). For a
front near the table, level-fingered and pitched down (``low_push_quat``: the white cabinet's bottom
drawer, 5 cm over the table, 3 of 3). Neither closes the wooden cabinet's bottom drawer (its front
facing the robot's side, 5 cm over the table: the pitched hand runs into joint limits, the tilted one
stops on what stands in front): the card says so.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from policies import primitives as P
from policies.tamp.knowledge import FixtureBody
from policies.tamp.problem import SHUT_AT, TABLE_TOP_Z, RegionRef

STANDOFF = 0.06  # m before the handle the push starts
ABOVE = 0.08  # m over the start the hand arrives before going down to it
INTO = 0.005  # m past the handle's centre the contact is aimed
OVERPUSH = 0.02  # m the push aims past the closed place (it stops once the joint reads shut)
LOW_FRONT = 0.07  # m: a handle lower than this over the table is pushed with the low hand
PUSH_STEPS = 150  # actions the push may take
PAST_SHUT = 0.001  # m past the closed end the push goes on to, so a joint read at its end is not left short
BACK_OFF = 0.05  # m the hand backs away from the front afterwards
PUSH_TILT = 0.3  # rad the top-down pushing hand leans, fingertips first, toward the push
HOME_NEAR = 0.1  # m: a hand farther than this from home goes home before turning into a pushing hand


def pushing_quat(d: np.ndarray, low: bool) -> np.ndarray:
    """The hand that pushes a front along ``d``: pitched and level-fingered near the table, else top-down
    with the fingers across the push, leaning PUSH_TILT fingertips first."""
    if low:
        return P.low_push_quat(d)
    upright = Rotation.from_quat(P.top_down_quat(float(np.arctan2(d[1], d[0]))))
    k = np.cross([0.0, 0.0, 1.0], d)
    k = k / float(np.linalg.norm(k))
    for sign in (1.0, -1.0):
        leaning = Rotation.from_rotvec(sign * PUSH_TILT * k) * upright
        if float(np.dot(leaning.apply([0.0, 0.0, 1.0]), d)) > 0.0:  # the fingers (site z) lean toward d
            return leaning.as_quat()
    raise AssertionError("one of the two leanings points the fingers along the push")


def outward(ref: RegionRef) -> np.ndarray:
    """The fixture-frame unit direction the drawer opens toward (opening lowers the joint when its open
    range lies below zero, so the interior moves against its slide vector)."""
    spec = ref.spec
    assert spec.slide is not None and spec.open_below is not None
    s = np.asarray(spec.slide[:2], float)
    s = s / float(np.linalg.norm(s))
    return -s if spec.open_below < 0 else s


def handle_point(ref: RegionRef, body: FixtureBody) -> tuple[np.ndarray, np.ndarray]:
    """(world position of the handle's centre, world unit direction the drawer closes along)."""
    spec = ref.spec
    assert spec.front_height is not None
    u = outward(ref)
    front = float(np.dot(np.asarray(body.offset, float), u) + np.dot(np.asarray(body.half_size, float), np.abs(u)))
    out_of_centre = front - float(np.dot(np.asarray(spec.offset[:2], float), u))  # region centre -> front face
    c, s = math.cos(ref.yaw), math.sin(ref.yaw)
    world_u = np.array([c * u[0] - s * u[1], s * u[0] + c * u[1]])
    handle = np.array([*(ref.centre[:2] + world_u * out_of_centre), ref.centre[2] + spec.front_height])
    return handle, np.array([-world_u[0], -world_u[1], 0.0])


def push_shut(ctx: P.MotionContext, ref: RegionRef, body: FixtureBody, joint: str) -> P.Motion:
    """Push the drawer of ``ref`` shut; True once perception reads its joint (``joint``) shut."""
    handle, d = handle_point(ref, body)
    low = float(handle[2]) - TABLE_TOP_Z < LOW_FRONT
    quat = pushing_quat(d, low)
    contact = handle + d * INTO
    start = contact - d * STANDOFF
    ctx.log.append(f"push-shut {ref.name}: handle {np.round(handle, 3).tolist()}, along {np.round(d[:2], 2).tolist()}"
                   f"{' (low front)' if low else ''}")

    def value() -> float:
        return float(ctx.obs.articulation.get(joint, -1.0))

    if float(np.linalg.norm(ctx.eef.pos - P.HOME.pos)) > HOME_NEAR:
        # Both pushing hands are reached from home (every measured close started there); turned into it from
        # over the drawer just filled, the pitched one ran the wrist into its limits (white cabinet, 2 of 5:
        # 538 of 576 actions clipped).
        yield from P.go_home(ctx)
    yield from P.set_gripper(ctx, close=True, steps=6)
    path = [P.Pose(start + [0.0, 0.0, ABOVE], quat), P.Pose(start, quat)]
    yield from P.move_through(ctx, path, max_steps_each=150)
    end = P.Pose(contact + d * (abs(value()) + OVERPUSH), quat)
    for _ in range(PUSH_STEPS):
        if value() > SHUT_AT + PAST_SHUT:
            break
        yield ctx.action(end, 0.6)
    shut = value() >= SHUT_AT
    ctx.log.append(f"push-shut {ref.name}: pushed from {np.round(start, 3).tolist()} to "
                   f"{np.round(ctx.eef.pos, 3).tolist()}, joint {value():.3f}")
    yield from P.move_to(ctx, ctx.eef.at(ctx.eef.pos - d * BACK_OFF), pos_tol=0.02, rot_tol=0.3, max_steps=40)
    yield from P.lift_to(ctx, max(float(ctx.eef.pos[2]), float(handle[2]) + 0.1))
    if not shut:
        ctx.log.append(f"push-shut {ref.name}: the joint reads {value():.3f} after the push")
    return shut
