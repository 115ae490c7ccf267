"""Grasp choices of the privileged expert, from true object geometry.

Objects narrower than the hand (8 cm) are grasped top-down across their thinnest horizontal
extent; wide, hollow ones (bowls, plates: 11+ cm) by the rim on the side nearest the robot,
fingers straddling the rim wall; tall ones (bottles) near the top of the body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.expert.scene import SceneTruth
from policies import primitives as P
from policies.top_grasp import HAND_SPAN, TALL, top_grasp_depth

RIM_KEYWORDS = ("bowl", "plate", "ramekin")


@dataclass(frozen=True)
class Grasp:
    pose: P.Pose
    kind: str  # "rim", "top", "tall"
    yaw: float = 0.0


def _wrap_half_pi(a: float) -> float:
    """Fingers are symmetric: a grasp yaw and yaw + pi are the same grasp; keep |yaw| <= pi/2."""
    while a > np.pi / 2:
        a -= np.pi
    while a < -np.pi / 2:
        a += np.pi
    return a


def grasp_for(truth: SceneTruth, obj: str) -> Grasp:
    lo, hi = truth.object_box(obj)
    centre = (lo + hi) / 2
    ext = hi - lo
    origin = truth.body_pos(obj)
    if any(k in obj for k in RIM_KEYWORDS) and min(ext[0], ext[1]) > HAND_SPAN:
        # Fingers straddle the rim wall, so they separate along the radius at the grasp point. Rim
        # points all round are candidates; the robot side (-x) is preferred unless the hand would
        # hit something there (an open drawer above the bowl, a neighbouring object).
        z = hi[2] - 0.012
        radius = 0.5 * min(ext[0], ext[1]) - 0.006
        obstacles = obstacles_around(truth, obj, lo[2])
        best: tuple[float, list[float], float] | None = None
        for k in range(16):
            phi = np.pi + k * np.pi / 8  # start at the robot side
            pos = [origin[0] + radius * np.cos(phi), origin[1] + radius * np.sin(phi), z]
            yaw = _wrap_half_pi(phi - np.pi / 2)
            score = hand_overlap(np.array(pos), yaw, obstacles) + 1e-7 * (1 + np.cos(phi))
            if best is None or score < best[0] - 1e-9:
                best = (score, pos, yaw)
        assert best is not None
        _, pos, yaw = best
        return Grasp(P.top_down_pose(pos, yaw=yaw), "rim", yaw)
    z = hi[2] - top_grasp_depth(float(ext[2]))
    pos = [centre[0], centre[1], z]
    # Across the thinnest horizontal axis, or across the other one where that fits the hand too and
    # leaves the hand clear of the neighbours (a box among others in a crowded basket scene).
    yaws = _closing_yaws(truth, obj)
    obstacles = obstacles_around(truth, obj, lo[2])
    yaw = min(yaws, key=lambda y: hand_overlap(np.array(pos), y, obstacles) + 1e-9 * yaws.index(y))
    return Grasp(P.top_down_pose(pos, yaw=yaw), "tall" if ext[2] > TALL else "top", yaw)


def _closing_yaws(truth: SceneTruth, obj: str) -> list[float]:
    """Yaws at which the fingers (site x = world +y at yaw 0) close across the object: its thinnest
    horizontal axis first, then the other horizontal axis when it is narrower than the hand; both taken
    from its largest collision box."""
    geoms = truth.collision_geoms(obj)
    if not geoms:
        return [0.0]
    g = max(geoms, key=lambda g: float(np.prod(truth.model.geom_size[g])))
    R = np.array(truth.data.geom_xmat[g], float).reshape(3, 3)
    size = np.array(truth.model.geom_size[g], float)
    # Local axes that lie mostly horizontal, thinnest first.
    horiz = sorted((i for i in range(3) if abs(R[2, i]) < 0.7), key=lambda i: size[i])
    if not horiz:
        return [0.0]
    out = []
    for k, i in enumerate(horiz[:2]):
        if k and 2 * size[i] > HAND_SPAN:
            break
        angle = float(np.arctan2(R[1, i], R[0, i]))  # the direction the fingers must separate along
        out.append(_wrap_half_pi(angle - np.pi / 2))
    return out


def obstacles_around(truth: SceneTruth, obj: str, floor_z: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """World AABBs of collision geoms other than the object, the robot and the supporting surface."""
    own = set(truth.collision_geoms(obj))
    out = []
    for g in range(truth.model.ngeom):
        if g in own or not truth.collides(g) or truth.model.geom_group[g] != 0:
            continue
        body = truth.model.body(int(truth.model.geom_bodyid[g])).name
        if body.startswith(("robot0_", "gripper0_", "mount0_")) or int(truth.model.geom_bodyid[g]) == 0:
            continue
        lo, hi = truth.geom_aabb(g)
        if hi[2] < floor_z + 0.01 or np.any(hi - lo > 1.0):  # the table top and other floors
            continue
        out.append((lo, hi))
    return out


def box_overlap(a_lo: np.ndarray, a_hi: np.ndarray, b_lo: np.ndarray, b_hi: np.ndarray) -> float:
    d = np.minimum(a_hi, b_hi) - np.maximum(a_lo, b_lo)
    return float(np.prod(d)) if np.all(d > 0) else 0.0


def hand_overlap(grasp: np.ndarray, yaw: float, obstacles: list[tuple[np.ndarray, np.ndarray]]) -> float:
    """Volume (m^3) by which a top-down Panda hand at ``grasp`` would overlap obstacles (1 cm margin).

    The hand is two boxes, measured on robosuite's Panda hand: open fingers (8 cm along the finger
    axis, up to 2 cm above the grasp point) and the palm and wrist above them, 21 cm along it.
    """
    f = np.array([-np.sin(yaw), np.cos(yaw)])  # finger axis in world xy (site x)
    boxes = []
    for along, across, z0, z1 in ((0.05, 0.015, -0.01, 0.02), (0.105, 0.04, 0.02, 0.20)):
        half = np.abs(f) * along + np.abs(f[::-1]) * across
        lo = np.array([grasp[0] - half[0], grasp[1] - half[1], grasp[2] + z0]) - 0.01
        hi = np.array([grasp[0] + half[0], grasp[1] + half[1], grasp[2] + z1]) + 0.01
        boxes.append((lo, hi))
    return sum(box_overlap(lo, hi, o_lo, o_hi) for lo, hi in boxes for o_lo, o_hi in obstacles)


def escape_shift(truth: SceneTruth, obj: str, grasp: P.Pose, yaw: float) -> np.ndarray:
    """A short horizontal slide (xy, m) after grasping that frees the hand's vertical lift column.

    Zero when lifting straight up is clear. Otherwise the smallest of 3-12 cm in eight directions
    whose column is clear (e.g. a bowl lying partly under an open drawer is dragged out first).
    """
    lo, _ = truth.object_box(obj)
    obstacles = obstacles_around(truth, obj, lo[2])

    def column(xy: np.ndarray) -> float:
        total = 0.0
        for dz in (0.0, 0.06, 0.12):
            total += hand_overlap(np.array([xy[0], xy[1], grasp.pos[2] + dz]), yaw, obstacles)
        return total

    here = np.asarray(grasp.pos[:2], float)
    if column(here) <= 1e-9:
        return np.zeros(2)
    best = (column(here), np.zeros(2))
    for dist in (0.03, 0.06, 0.09, 0.12):
        for k in range(8):
            d = dist * np.array([np.cos(k * np.pi / 4), np.sin(k * np.pi / 4)])
            c = column(here + d)
            if c <= 1e-9:
                return d
            if c < best[0] - 1e-9:
                best = (c, d)
    return best[1]


def carry_height(truth: SceneTruth, obj: str, grip_z: float, safe_z: float, *, margin: float = 0.025,
                 ceiling: float = 1.22) -> float:
    """Transport height for the hand holding ``obj``: ``safe_z``, or higher when the walls around the
    object's start (an open drawer's sides and front) rise above what the held object would clear.

    Measured in lh06 (bowl taken out of the open top drawer, walls up to z 1.12): carried at the
    default 1.15 m the bowl's bottom (4 cm below the grip) caught the drawer front and fell out.
    """
    lo, hi = truth.object_box(obj)
    below = max(0.0, grip_z - float(lo[2]))  # how far the held object hangs below the grip site
    top = 0.0
    for o_lo, o_hi in obstacles_around(truth, obj, float(lo[2])):
        near = np.all(o_hi[:2] > lo[:2] - 0.06) and np.all(o_lo[:2] < hi[:2] + 0.06)
        if near:
            top = max(top, float(o_hi[2]))
    return float(min(ceiling, max(safe_z, top + below + margin)))
