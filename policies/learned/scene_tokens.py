"""The input adapter of the generalist policy (bc_libero): an Observation as a set of scene tokens.

One token per perceived body (objects and fixtures) and one per perceived articulation joint (a
drawer's slide, a knob's or a door's hinge), each a vector of ``TOKEN_DIM`` numbers plus the text of
what it is, which the network embeds with MiniLM like the instruction:

    kind        2  is a body, is a joint
    rel         3  its position minus the grip site's (the reported frame, sim/frame.py)
    pos         3  its position
    local       3  the grip site in its frame (its rotation transposed times rel, negated)
    rot         6  two columns of its rotation
    box         6  its perceived box (lowest and highest corner about its origin; zeros if none)
    joint       1  the joint's value (joint tokens; 0 for bodies)
    role        2  is the subtask's object, is its target (both 0 for a whole-task instruction)

A joint token carries its fixture's pose and box (perception reports the cabinet, not the drawer).
Token text is the thing's type without its instance number ("akita black bowl", "wooden cabinet top
level"), so two bowls differ only by where they are: the network has no token order to read either
(no positional encoding; tokens are sorted by name only for reproducibility), so which bowl the
instruction means must come from where the bowls are, not from LIBERO's numbering.

The same adapter serves a whole LIBERO instruction (no roles: the policy must find what the words
refer to) and a grounded harness subtask (the subtask's object and target flagged, its templated or
given instruction as the words). Everything is read from the Observation: no ground truth.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from core.errors import OutOfCompetence
from policies.learned.features import resolve_joint, resolve_name
from sim.subtasks import ARTICULATED_SKILLS, Subtask
from sim.types import Observation

TOKEN_DIM = 26
ROBOT_DIM = 16
ROLE_SLICE = slice(24, 26)
JOINT_COL = 23
_LEVEL_WORDS = ("top", "middle", "bottom", "left", "right", "front", "back", "upper", "lower")


def body_text(name: str) -> str:
    """'akita_black_bowl_2' -> 'akita black bowl'; 'wooden_cabinet_1' -> 'wooden cabinet'."""
    return re.sub(r"_\d+(_.*)?$", "", name).replace("_", " ")


def joint_text(joint: str) -> str:
    """'wooden_cabinet_1_top_level' -> 'wooden cabinet top level'; 'flat_stove_1_button' -> 'flat stove button'."""
    return re.sub(r"_\d+_", "_", joint).replace("_", " ")


@dataclass(frozen=True)
class SceneLayout:
    """Which tokens a scene has: its perceived bodies and joints (fixed through an episode)."""

    bodies: tuple[str, ...]
    joints: tuple[str, ...]
    owners: tuple[int, ...]  # per joint: index of the body it belongs to, -1 when none is perceived

    @property
    def n(self) -> int:
        return len(self.bodies) + len(self.joints)

    def texts(self) -> list[str]:
        return [body_text(b) for b in self.bodies] + [joint_text(j) for j in self.joints]


def layout_of(bodies: Sequence[str], joints: Sequence[str]) -> SceneLayout:
    b = tuple(sorted(bodies))
    j = tuple(sorted(joints))
    owners = []
    for joint in j:
        owner = resolve_name(joint, b)
        owners.append(b.index(owner) if owner is not None else -1)
    return SceneLayout(b, j, tuple(owners))


def observation_layout(obs: Observation) -> SceneLayout:
    return layout_of(list(obs.perception), list(obs.articulation))


def observation_arrays(obs: Observation, layout: SceneLayout) -> tuple[np.ndarray, ...]:
    """(robot (16,), body pos (B,3), quat (B,4) x y z w, box (B,6), joint values (J,)) of one observation;
    a body or joint of the layout no longer perceived raises OutOfCompetence (nothing is made up)."""
    missing = [b for b in layout.bodies if b not in obs.perception] + \
              [j for j in layout.joints if j not in obs.articulation]
    if missing:
        raise OutOfCompetence(f"{missing[0]!r} left the perceived scene during the rollout")
    pos = np.array([obs.perception[b].position for b in layout.bodies], float).reshape(-1, 3)
    quat = np.array([obs.perception[b].quaternion for b in layout.bodies], float).reshape(-1, 4)
    box = np.zeros((len(layout.bodies), 6))
    for i, b in enumerate(layout.bodies):
        bx = obs.perception[b].box
        if bx is not None:
            box[i] = np.asarray(bx, float).reshape(-1)[:6]
    jv = np.array([obs.articulation[j] for j in layout.joints], float)
    return np.asarray(obs.robot_state, float), pos, quat, box, jv


def _quat_mats(quat: np.ndarray) -> np.ndarray:
    """(..., 4) x y z w -> (..., 3, 3), vectorised."""
    q = quat / np.maximum(np.linalg.norm(quat, axis=-1, keepdims=True), 1e-9)
    x, y, z, w = (q[..., i] for i in range(4))
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def tokens(layout: SceneLayout, robot: np.ndarray, pos: np.ndarray, quat: np.ndarray, box: np.ndarray,
           joints: np.ndarray, roles: np.ndarray | None = None) -> np.ndarray:
    """Token features, vectorised over leading time axes: robot (..., 16), pos (..., B, 3), quat (..., B, 4),
    box (..., B, 6), joints (..., J); roles (..., B + J, 2) or None. Returns (..., B + J, TOKEN_DIM) float32."""
    eef = robot[..., None, 7:10]
    R = _quat_mats(quat)  # (..., B, 3, 3)
    own = np.array([o if o >= 0 else 0 for o in layout.owners], int)
    has_owner = np.array([o >= 0 for o in layout.owners], float)
    j_pos = pos[..., own, :] * has_owner[:, None]
    j_R = R[..., own, :, :]
    j_box = box[..., own, :] * has_owner[:, None]
    all_pos = np.concatenate([pos, j_pos], axis=-2)
    all_R = np.concatenate([R, j_R], axis=-3)
    all_box = np.concatenate([box, j_box], axis=-2)
    rel = all_pos - eef
    local = -np.einsum("...ji,...j->...i", all_R, rel)
    rot6 = np.concatenate([all_R[..., :, 0], all_R[..., :, 1]], axis=-1)
    nb, nj = len(layout.bodies), len(layout.joints)
    shape = all_pos.shape[:-1]
    kind = np.zeros(shape + (2,))
    kind[..., :nb, 0] = 1.0
    kind[..., nb:, 1] = 1.0
    jcol = np.zeros(shape + (1,))
    if nj:
        jcol[..., nb:, 0] = joints
    role = np.zeros(shape + (2,)) if roles is None else np.broadcast_to(roles, shape + (2,))
    out = np.concatenate([kind, rel, all_pos, local, rot6, all_box, jcol, role], axis=-1)
    assert out.shape[-1] == TOKEN_DIM
    return out.astype(np.float32)


def subtask_roles(layout: SceneLayout, subtask: Subtask) -> np.ndarray:
    """(B + J, 2): which tokens are the subtask's object and its target. Refuses (OutOfCompetence)
    what it cannot flag: an object, target or part joint that is not perceived."""
    roles = np.zeros((layout.n, 2), np.float32)
    joints = dict.fromkeys(layout.joints, 0.0)
    for col, name in ((0, subtask.obj), (1, subtask.target)):
        if name is None:
            continue
        body = resolve_name(name, layout.bodies)
        if body is None:
            raise OutOfCompetence(f"{name!r} is not among the perceived objects; this policy's input needs it",
                                  details={"perceived": list(layout.bodies)})
        roles[layout.bodies.index(body), col] = 1.0
        wants_joint = (col == 0 and subtask.skill in ARTICULATED_SKILLS) or \
            (col == 1 and any(f"_{w}_" in f"_{name}_" for w in _LEVEL_WORDS))
        if wants_joint:
            joint = resolve_joint(name, joints)
            if joint is None and col == 0:
                raise OutOfCompetence(f"no perceived articulation joint for {name!r}; this policy needs its value",
                                      details={"articulation": list(layout.joints)})
            if joint is not None:
                roles[len(layout.bodies) + layout.joints.index(joint), col] = 1.0
    return roles
