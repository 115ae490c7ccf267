"""The input adapter of the learned policies: session Observation + Subtask -> one feature vector.

What the network sees is only what a perception system reports (the session's noisy object poses and
articulation values) plus proprioception — never simulator ground truth — so that a learned policy's
competence is bounded by what it can perceive and what its demonstrations covered:

    robot      16  joint positions (7), grip-site position (3), grip-site quaternion x y z w (4), fingers (2)
    anchor     12  anchor -> end effector in the world frame (3) and in the anchor's frame (3);
                   end-effector orientation in the anchor's frame (6: two columns of the rotation)
    target      6  target -> end effector (3), target -> anchor (3); zeros when the subtask has no target
    joint       2  the articulation value of the part (rad or m) and a flag that one was perceived
    language  384  MiniLM embedding of the instruction (language.py), appended by the caller

Positions relative to the anchor, expressed in its frame, make a demonstration recorded with the
cabinet at one place usable with the cabinet elsewhere (within the range the demos covered).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from core.errors import OutOfCompetence
from sim.subtasks import Subtask
from sim.types import ObjectPose, Observation

STATE_DIM = 16 + 12 + 6 + 2
_PART_WORDS = ("top", "middle", "bottom", "left", "right", "front", "back", "upper", "lower")


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion given as x y z w."""
    x, y, z, w = (float(v) for v in q)
    n = x * x + y * y + z * z + w * w
    if n < 1e-12:
        return np.eye(3)
    s = 2.0 / n
    return np.array([
        [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
        [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
        [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
    ])


def resolve_name(name: str, names: Iterable[str]) -> str | None:
    """The perceived name standing for ``name``: itself, or the longest perceived prefix of it.

    Subtasks name parts (``wooden_cabinet_1_top_region``); perception may report only the fixture
    (``wooden_cabinet_1``). Nothing is invented: an unperceived name gives None.
    """
    names = list(names)
    if name in names:
        return name
    best: str | None = None
    for key in names:
        if name.startswith(key + "_") and (best is None or len(key) > len(best)):
            best = key
    return best


def resolve_perceived(name: str, perception: Mapping[str, ObjectPose]) -> ObjectPose | None:
    """The perceived pose standing for ``name`` (see :func:`resolve_name`)."""
    key = resolve_name(name, perception)
    return perception[key] if key is not None else None


def resolve_joint(part: str, articulation: dict[str, float]) -> str | None:
    """The perceived articulation joint of a part: same fixture prefix, same part word if any."""
    m = re.match(r"^(.*?_\d+)", part)  # the fixture: wooden_cabinet_1 of wooden_cabinet_1_top_region
    prefix = m.group(1) if m else part
    candidates = [j for j in articulation if j.startswith(prefix)]
    if not candidates:
        return None
    words = [w for w in _PART_WORDS if f"_{w}_" in f"_{part}_"]
    if words:
        matching = [j for j in candidates if any(f"_{w}" in j for w in words)]
        if matching:
            candidates = matching
        elif len(candidates) > 1:
            return None
    return sorted(candidates)[0]


@dataclass(frozen=True)
class Grounding:
    """Which perceived things a subtask's features are built from (kept for the failure reason)."""

    anchor: str
    target: str | None
    joint: str | None


def ground(subtask: Subtask, obs: Observation, *, needs_joint: bool) -> Grounding:
    """Find the perceived anchor (and target, joint) or say, before acting, why there is none."""
    anchor = resolve_perceived(subtask.obj, obs.perception)
    if anchor is None:
        raise OutOfCompetence(
            f"{subtask.obj!r} is not among the perceived objects; this policy's input needs its pose",
            details={"perceived": sorted(obs.perception)},
        )
    target_name: str | None = None
    if subtask.target:
        target = resolve_perceived(subtask.target, obs.perception)
        if target is None:
            raise OutOfCompetence(f"target {subtask.target!r} is not perceived; this policy needs its pose",
                                  details={"perceived": sorted(obs.perception)})
        target_name = target.name
    joint = resolve_joint(subtask.obj, obs.articulation) if needs_joint else None
    if needs_joint and joint is None:
        raise OutOfCompetence(f"no perceived articulation joint for {subtask.obj!r}; this policy's "
                              "input needs the part's joint value",
                              details={"articulation": sorted(obs.articulation)})
    return Grounding(anchor=anchor.name, target=target_name, joint=joint)


def state_features(obs: Observation, g: Grounding) -> np.ndarray:
    """The numeric part of the input (STATE_DIM floats) for a grounded subtask."""
    rs = np.asarray(obs.robot_state, dtype=np.float64)
    eef = rs[7:10]
    r_eef = quat_to_mat(rs[10:14])
    anchor = obs.perception.get(g.anchor)
    if anchor is None:  # lost from view mid-rollout: keep the last frame's meaning impossible to fake
        raise OutOfCompetence(f"{g.anchor!r} left the perceived objects during the rollout")
    r_a = quat_to_mat(anchor.quaternion)
    d_world = eef - anchor.position
    d_local = r_a.T @ d_world
    rot_local = (r_a.T @ r_eef)[:, :2].T.reshape(-1)
    tgt = np.zeros(6)
    if g.target is not None and g.target in obs.perception:
        t = obs.perception[g.target].position
        tgt = np.concatenate([eef - t, anchor.position - t])
    joint = np.zeros(2)
    if g.joint is not None and g.joint in obs.articulation:
        joint = np.array([float(obs.articulation[g.joint]), 1.0])
    return np.concatenate([rs, d_world, d_local, rot_local, tgt, joint]).astype(np.float32)
