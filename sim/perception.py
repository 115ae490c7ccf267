"""What the session's perception adds to the true state: pose noise and each object's box.

A perception pipeline that segments an object in a depth image reports where it is and how big it is.
The session stands that in with the object's collision geometry (the geoms of its body subtree that
take part in contacts), measured once per object, with the session's pose noise added per reading, the
same way it perturbs positions. The box is expressed relative to the body origin in the object's
*upright frame*: world z up, x turned by the object's heading (the yaw of its body x axis). That is the
frame in which a top-down grasp is described, so a consumer can turn the box with the perceived yaw.
"""

from __future__ import annotations

from collections.abc import Container, Iterable
from typing import Any

import numpy as np

COLLISION_GROUP = 0  # LIBERO puts collision geoms in group 0, visual meshes in group 1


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


def _subtree(model, root: int) -> set[int]:
    out = {root}
    for b in range(model.nbody):
        p = b
        while p > 0:
            if p == root:
                out.add(b)
                break
            p = int(model.body_parentid[p])
    return out


def collision_geoms(model, body: int) -> list[int]:
    """Geoms of the body's subtree that take part in contacts."""
    bodies = _subtree(model, body)
    return [g for g in range(model.ngeom)
            if int(model.geom_bodyid[g]) in bodies and model.geom_group[g] == COLLISION_GROUP
            and (model.geom_contype[g] or model.geom_conaffinity[g])]


_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def upright_box(model, data, body: int, geoms: list[int]) -> np.ndarray | None:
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

    def __init__(self, model, bodies: dict[str, int]):
        self._bodies = bodies
        self._geoms = {name: collision_geoms(model, b) for name, b in bodies.items()}
        self._model = model

    def read(self, data, name: str, std: float, rng: np.random.Generator) -> np.ndarray | None:
        if name not in self._bodies:
            return None
        box = upright_box(self._model, data, self._bodies[name], self._geoms[name])
        if box is not None and std > 0:
            box = box + rng.normal(scale=std, size=box.shape)
        return box
