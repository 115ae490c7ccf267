"""What the session's perception adds to the true state: pose noise and each object's box.

A perception pipeline that segments an object in a depth image reports where it is and how big it is.
The session stands that in with the object's collision geometry (the geoms of its body subtree that
take part in contacts), measured once per object, with the session's pose noise added per reading, the
same way it perturbs positions. The box is expressed relative to the body origin in the object's
*upright frame*: world z up, x turned by the object's heading (the yaw of its body x axis). That is the
frame in which a top-down grasp is described, so a consumer can turn the box with the perceived yaw.

Without pose noise an observation's perception is a :class:`PerceivedScene`: the frames of that instant
are copied (microseconds) and each object's pose and box computed when a consumer first reads it. A
policy reads the one or two objects it acts on; the boxes of every fixture were computed on every step
for nobody (measured: 7% of a rollout's time).
"""

from __future__ import annotations

from collections.abc import Container, Iterable, Iterator, Mapping
from typing import Any, Protocol

import numpy as np

from sim.types import ObjectPose

COLLISION_GROUP = 0  # LIBERO puts collision geoms in group 0, visual meshes in group 1


class Frames(Protocol):
    """The body and geom frames a box is measured in: MuJoCo's ``MjData`` or a :class:`Kinematics` copy."""

    @property
    def xpos(self) -> np.ndarray: ...

    @property
    def xmat(self) -> np.ndarray: ...

    @property
    def geom_xpos(self) -> np.ndarray: ...

    @property
    def geom_xmat(self) -> np.ndarray: ...


def small_rotation_xyzw(q_xyzw: np.ndarray, rot_std: float, rng: np.random.Generator) -> np.ndarray:
    """Compose a random rotation of Gaussian angle ``rot_std`` with a unit quaternion (x y z w)."""
    if rot_std <= 0:
        return q_xyzw
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    half = 0.5 * rng.normal() * rot_std
    dx, dy, dz = np.sin(half) * axis
    dw = np.cos(half)
    x, y, z, w = q_xyzw
    out = np.array([
        dw * x + dx * w + dy * z - dz * y,
        dw * y - dx * z + dy * w + dz * x,
        dw * z + dx * y - dy * x + dz * w,
        dw * w - dx * x - dy * y - dz * z,
    ])
    return out / np.linalg.norm(out)


def xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo's w x y z quaternion as the x y z w the project reports."""
    return np.array([q_wxyz[1], q_wxyz[2], q_wxyz[3], q_wxyz[0]], dtype=float)


def state_ranges(objects: Iterable[Any], joints: Container[str]) -> dict[str, dict[str, list[float]]]:
    """Each of ``joints``' state ranges from its object's own model: LIBERO's ``default_open_ranges`` /
    ``default_close_ranges`` or ``default_turnon_ranges`` / ``default_turnoff_ranges``, keyed open, close,
    turnon, turnoff. A fixture's definition of its states (a drawer is open past 14 cm of travel), as a
    state classifier would be trained to it."""
    out: dict[str, dict[str, list[float]]] = {}
    for obj in objects:
        ranges = (getattr(obj, "object_properties", None) or {}).get("articulation") or {}
        spec = {k[len("default_"):-len("_ranges")]: [float(x) for x in v] for k, v in ranges.items()
                if k.startswith("default_") and k.endswith("_ranges") and len(v) == 2}
        for j in getattr(obj, "joints", []):
            if j in joints and spec:
                out[j] = spec
    return out


def heading(R: np.ndarray) -> float:
    """Yaw of a frame's x axis projected on the world xy plane."""
    return float(np.arctan2(R[1, 0], R[0, 0]))


def _subtree(model: Any, root: int) -> set[int]:
    out = {root}
    for b in range(model.nbody):
        p = b
        while p > 0:
            if p == root:
                out.add(b)
                break
            p = int(model.body_parentid[p])
    return out


def collision_geoms(model: Any, body: int) -> list[int]:
    """Geoms of the body's subtree that take part in contacts."""
    bodies = _subtree(model, body)
    return [g for g in range(model.ngeom)
            if int(model.geom_bodyid[g]) in bodies and model.geom_group[g] == COLLISION_GROUP
            and (model.geom_contype[g] or model.geom_conaffinity[g])]


_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def upright_box(model: Any, data: Frames, body: int, geoms: list[int]) -> np.ndarray | None:
    """(2, 3) array: lowest and highest corner of the body's collision geometry (``geoms``, from
    :func:`collision_geoms`), relative to the body origin, in its upright frame. None without geoms."""
    if not geoms:
        return None
    origin = np.asarray(data.xpos[body], float)
    psi = heading(np.asarray(data.xmat[body], float).reshape(3, 3))
    c, s = np.cos(psi), np.sin(psi)
    to_upright = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # R_z(-psi)
    pts = []
    for g in geoms:
        centre, half = model.geom_aabb[g][:3], model.geom_aabb[g][3:]
        local = centre + _CORNERS * half  # the geom's own AABB corners (mesh geoms included)
        R = np.asarray(data.geom_xmat[g], float).reshape(3, 3)
        world = np.asarray(data.geom_xpos[g], float) + local @ R.T
        pts.append((world - origin) @ to_upright.T)
    p = np.concatenate(pts)
    return np.stack([p.min(axis=0), p.max(axis=0)])


class ShapeSensor:
    """Reads the perceived boxes of a scene's objects and fixtures (geom lists found once)."""

    def __init__(self, model: Any, bodies: dict[str, int]) -> None:
        self._bodies = bodies
        self._geoms = {name: collision_geoms(model, b) for name, b in bodies.items()}
        self._model = model

    def read(self, data: Frames, name: str, std: float = 0.0,
             rng: np.random.Generator | None = None) -> np.ndarray | None:
        if name not in self._bodies:
            return None
        box = upright_box(self._model, data, self._bodies[name], self._geoms[name])
        if box is not None and std > 0:
            assert rng is not None, "a noisy reading needs the session's generator"
            box = box + rng.normal(scale=std, size=box.shape)
        return box


class Kinematics:
    """The body and geom frames of one instant, copied from ``MjData``: what a perception reading uses,
    so that a reading made after the simulator moved on still describes that instant."""

    __slots__ = ("geom_xmat", "geom_xpos", "xmat", "xpos", "xquat")

    def __init__(self, data: Any) -> None:
        self.xpos = np.array(data.xpos)
        self.xquat = np.array(data.xquat)
        self.xmat = np.array(data.xmat)
        self.geom_xpos = np.array(data.geom_xpos)
        self.geom_xmat = np.array(data.geom_xmat)


class PerceivedScene(Mapping[str, ObjectPose]):
    """Noise-free perceived poses (with boxes) of the named bodies at one instant, each object computed
    on its first read and then kept, so it reads like the dict it stands for."""

    def __init__(self, bodies: Mapping[str, int], frames: Kinematics, shapes: ShapeSensor, offset: np.ndarray) -> None:
        self._bodies = bodies
        self._frames = frames
        self._shapes = shapes
        self._offset = np.array(offset, dtype=float)
        self._read: dict[str, ObjectPose] = {}

    def __getitem__(self, name: str) -> ObjectPose:
        pose = self._read.get(name)
        if pose is None:
            b = self._bodies[name]  # KeyError for a name the scene lacks, as a dict would raise
            f = self._frames
            pose = ObjectPose(name, f.xpos[b] + self._offset, xyzw(f.xquat[b]), box=self._shapes.read(f, name))
            self._read[name] = pose
        return pose

    def __iter__(self) -> Iterator[str]:
        return iter(self._bodies)

    def __len__(self) -> int:
        return len(self._bodies)
