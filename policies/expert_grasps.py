"""Grasp choices of the privileged expert, from true object geometry.

Objects narrower than the hand (8 cm) are grasped top-down across their thinnest horizontal
extent; wide, hollow ones (bowls, plates: 11+ cm) by the rim on the side nearest the robot,
fingers straddling the rim wall; tall ones (bottles) near the top of the body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from policies import primitives as P
from policies.expert_scene import SceneTruth

HAND_SPAN = 0.075  # widest thing the fingers close around, with a margin
RIM_KEYWORDS = ("bowl", "plate", "ramekin")


@dataclass(frozen=True)
class Grasp:
    pose: P.Pose
    kind: str  # "rim", "top", "tall"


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
        # Rim on the robot side (-x): the wall's normal is x, so fingers separate along world x.
        rim_x = lo[0] + 0.006
        z = hi[2] - 0.012
        return Grasp(P.top_down_pose([rim_x, origin[1], z], yaw=np.pi / 2), "rim")
    yaw = _thin_axis_yaw(truth, obj)
    height = ext[2]
    if height > 0.12:
        z = hi[2] - 0.04
        return Grasp(P.top_down_pose([centre[0], centre[1], z], yaw=yaw), "tall")
    z = hi[2] - min(0.025, height * 0.5)
    return Grasp(P.top_down_pose([centre[0], centre[1], z], yaw=yaw), "top")


def _thin_axis_yaw(truth: SceneTruth, obj: str) -> float:
    """Yaw so that the fingers (site x = world +y at yaw 0) close along the object's thinnest
    horizontal axis, taken from its largest collision box."""
    geoms = truth.collision_geoms(obj)
    if not geoms:
        return 0.0
    g = max(geoms, key=lambda g: float(np.prod(truth.model.geom_size[g])))
    R = np.array(truth.data.geom_xmat[g], float).reshape(3, 3)
    size = np.array(truth.model.geom_size[g], float)
    # Local axes that lie mostly horizontal; pick the thinnest of them.
    horiz = [i for i in range(3) if abs(R[2, i]) < 0.7]
    if not horiz:
        return 0.0
    i = min(horiz, key=lambda i: size[i])
    ax = R[:, i]
    angle = float(np.arctan2(ax[1], ax[0]))  # the direction the fingers must separate along
    return _wrap_half_pi(angle - np.pi / 2)
