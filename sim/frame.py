"""The frame every position is reported in: the robot's base frame, placed where LIBERO's kitchen and
tabletop scenes put the base.

LIBERO mounts the robot at different places per scene family: kitchen, libero_goal and the
roboharness_lh scenes at (-0.66, 0, 0.912), the study at (-0.75, 0, 0.912), the living room at
(-0.51, 0, 0.42) — the living-room table is half a metre lower. Policies, the safety filter and
the planners work in metres about the robot (reach, transport height, the workspace box), so the
session reports the grip site, perceived poses and the scene's map of regions translated by the
difference between this scene's base and the reference: in the kitchen scenes nothing changes, in
the living room everything reads as if the same table stood at kitchen height in front of the same
robot. The base's orientation is the same in every LIBERO scene (checked at every reset).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from core.errors import SimulationError

REFERENCE_BASE = np.array([-0.66, 0.0, 0.912])
ROBOT_BASE_BODY = "robot0_base"


def base_offset(model: Any, data: Any) -> np.ndarray:
    """What to add to a world position to express it in the reported frame."""
    b = model.body(ROBOT_BASE_BODY).id
    quat = np.asarray(data.xquat[b], float)
    if not np.allclose(np.abs(quat), [1.0, 0.0, 0.0, 0.0], atol=1e-6):
        raise SimulationError(f"the robot base is rotated in this scene (quaternion {quat.round(4).tolist()}); "
                              "only translated bases are supported")
    return REFERENCE_BASE - np.asarray(data.xpos[b], float)
