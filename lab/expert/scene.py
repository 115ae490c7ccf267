"""Privileged scene queries for the scripted expert: true poses, geoms, joints, surfaces.

Reads the ``model`` / ``data`` handles of ``SimSession.ground_truth()`` (raw MuJoCo). Only the
expert uses this module; agent-facing policies see perception, never these.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.perception import COLLISION_GROUP, collision_geoms


@dataclass(frozen=True)
class Articulation:
    kind: str  # "drawer" (slide joint) or "door" (hinge)
    joint: str
    qpos: float
    lo: float
    hi: float
    handle_pos: np.ndarray  # world position of the handle bar centre
    open_dir: np.ndarray  # world direction the handle moves when opening (drawers)
    axis_pos: np.ndarray  # hinge axis point (doors)
    axis: np.ndarray  # joint axis in world

    @property
    def open_travel(self) -> float:
        """How far (m) the handle must move to pass LIBERO's Open check (joint < -0.14), with margin."""
        return max(0.0, self.qpos - (self.lo + 0.005)) + 0.015

    @property
    def closed_travel(self) -> float:
        """How far (m) it must move back to pass Close (joint > 0)."""
        return max(0.0, 0.005 - self.qpos)


@dataclass(frozen=True)
class Knob:
    joint: str
    qpos: float
    grasp_pos: np.ndarray
    yaw: float  # yaw of the ridge's thin axis, for a top-down grasp across it


class SceneTruth:
    def __init__(self, truth: dict[str, Any]):
        self.model = truth["model"]
        self.data = truth["data"]
        self.poses = truth.get("object_poses", {})
        self.joints = truth.get("joint_qpos", {})
        # raw MuJoCo positions + this = the frame the session reports everything else in (sim/frame.py)
        self.offset = np.asarray(truth.get("frame_offset", np.zeros(3)), float)

    def at(self, raw: Any) -> np.ndarray:
        """A raw MuJoCo position in the session's reported frame."""
        return np.array(raw, float) + self.offset

    # ----- names ----------------------------------------------------------------------------------

    def _body_id(self, name: str) -> int | None:
        import mujoco

        for candidate in (f"{name}_main", name):
            i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, candidate)
            if i >= 0:
                return int(i)
        return None

    def has_body(self, name: str) -> bool:
        return name in self.poses or self._body_id(name) is not None

    def has_site(self, name: str) -> bool:
        import mujoco

        return mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name) >= 0

    def body_pos(self, name: str) -> np.ndarray:
        if name in self.poses:
            # object_poses is a snapshot; read live data instead so it tracks the current step
            pass
        i = self._body_id(name)
        if i is None:
            raise KeyError(name)
        return self.at(self.data.xpos[i])

    def site(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self.model.site(name)
        return (self.at(self.data.site_xpos[s.id]), np.array(self.model.site_size[s.id], float),
                np.array(self.data.site_xmat[s.id], float).reshape(3, 3))

    def collision_geoms(self, body_name: str) -> list[int]:
        i = self._body_id(body_name)
        return [] if i is None else collision_geoms(self.model, i)

    def collides(self, g: int) -> bool:
        """A geom takes part in contacts if either of its bit masks is set (LIBERO's microwave has
        contype 0, conaffinity 1)."""
        return bool(self.model.geom_contype[g] or self.model.geom_conaffinity[g])

    def geom_aabb(self, g: int) -> tuple[np.ndarray, np.ndarray]:
        """World axis-aligned box of a box/cylinder/capsule/sphere geom (half extents rotated)."""
        pos = self.at(self.data.geom_xpos[g])
        R = np.array(self.data.geom_xmat[g], float).reshape(3, 3)
        size = np.array(self.model.geom_size[g], float)
        t = int(self.model.geom_type[g])
        if t == 2:  # sphere
            half = np.full(3, size[0])
        elif t in (3, 5):  # capsule, cylinder: radius, half-length along local z
            r, h = size[0], size[1] + (size[0] if t == 3 else 0.0)
            half = np.abs(R) @ np.array([r, r, h])
        else:
            half = np.abs(R) @ size
        return pos - half, pos + half

    def object_box(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        geoms = self.collision_geoms(name)
        if not geoms:
            p = self.body_pos(name)
            return p - 0.02, p + 0.02
        boxes = [self.geom_aabb(g) for g in geoms]
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    # ----- surfaces -------------------------------------------------------------------------------

    def ray_down(self, start: np.ndarray, exclude_body: str | None = None, depth: float = 0.6) -> float:
        """World z of the first collision surface straight below ``start`` (start z - depth if none)."""
        import mujoco

        group = np.zeros(6, np.uint8)
        group[COLLISION_GROUP] = 1
        excl = self._body_id(exclude_body) if exclude_body else None
        geomid = np.array([-1], np.int32)
        dist = mujoco.mj_ray(self.model, self.data, np.asarray(start, float), np.array([0.0, 0.0, -1.0]),
                             group, 1, -1 if excl is None else excl, geomid)
        if dist < 0 or dist > depth:
            return float(start[2] - depth)
        return float(start[2] - dist)

    def target_surface(self, target: str, *, inside: bool, held: str | None = None) -> tuple[np.ndarray, float]:
        """(xy, surface z) where an object put on / in ``target`` comes to rest, at the target's centre
        (lab/expert/placing.py chooses a free point of a region instead)."""
        if self.has_site(target):
            pos, size, _ = self.site(target)
            start = pos.copy()
            if not inside:
                start[2] = pos[2] + 0.25
            return pos[:2].copy(), self.ray_down(start, exclude_body=held)
        lo, hi = self.object_box(target)
        xy = self.body_pos(target)[:2]
        z = self.ray_down(np.array([xy[0], xy[1], hi[2] + 0.2]), exclude_body=held)
        return xy, z

    # ----- articulated parts ----------------------------------------------------------------------

    def _joint_for(self, part: str) -> str | None:
        """A drawer region / fixture name -> its slide or hinge joint (e.g. *_top_region -> *_top_level)."""
        import mujoco

        names = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_JOINT, j) or "" for j in range(self.model.njnt)]
        base = part.removesuffix("_region")
        cands = [n for n in names if self.model.jnt_type[self.model.joint(n).id] in (2, 3)] if names else []
        for suffix in ("_level", "_joint", ""):
            if base + suffix in cands:
                return base + suffix
        # fixture prefix + level word, e.g. wooden_cabinet_1 + top
        for n in cands:
            if n.startswith(base):
                return n
        parts = base.rsplit("_", 1)
        if len(parts) == 2:
            for n in cands:
                if n.startswith(parts[0]) and parts[1] in n[len(parts[0]):]:
                    return n
        return None

    def articulation_for(self, part: str) -> Articulation | None:
        jname = self._joint_for(part)
        if jname is None:
            return None
        j = self.model.joint(jname)
        jid = j.id
        kind = "drawer" if int(self.model.jnt_type[jid]) == 2 else "door"
        if "button" in jname or "knob" in jname:
            return None
        qpos = float(self.data.qpos[self.model.jnt_qposadr[jid]])
        lo, hi = (float(v) for v in self.model.jnt_range[jid])
        axis = np.array(self.data.xaxis[jid], float)
        anchor = self.at(self.data.xanchor[jid])
        body = int(self.model.jnt_bodyid[jid])
        open_dir = -axis if kind == "drawer" else np.zeros(3)  # LIBERO drawers open toward negative qpos
        geoms = [g for g in range(self.model.ngeom) if int(self.model.geom_bodyid[g]) == body
                 and self.model.geom_group[g] == COLLISION_GROUP and self.collides(g)]
        if not geoms:
            return None
        if kind == "drawer":
            # The handle bar is the collision geom furthest out along the opening direction.
            g = max(geoms, key=lambda g: float(np.dot(self.data.geom_xpos[g], open_dir)))
        else:
            g = max(
                geoms, key=lambda g: float(np.linalg.norm(np.cross(self.at(self.data.geom_xpos[g]) - anchor, axis)))
            )
        return Articulation(kind, jname, qpos, lo, hi, self.at(self.data.geom_xpos[g]), open_dir,
                            anchor, axis)

    def knob_for(self, part: str) -> Knob | None:
        import mujoco

        names = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_JOINT, j) or "" for j in range(self.model.njnt)]
        cands = [n for n in names if n.startswith(part) and ("button" in n or "knob" in n)]
        if not cands:
            return None
        jname = cands[0]
        j = self.model.joint(jname)
        qpos = float(self.data.qpos[self.model.jnt_qposadr[j.id]])
        body = int(self.model.jnt_bodyid[j.id])
        geoms = [g for g in range(self.model.ngeom) if int(self.model.geom_bodyid[g]) == body
                 and self.model.geom_group[g] == COLLISION_GROUP and self.collides(g)]
        anchor = self.at(self.data.xanchor[j.id])
        top = max(self.geom_aabb(g)[1][2] for g in geoms) if geoms else anchor[2] + 0.03
        grasp = np.array([anchor[0], anchor[1], top - 0.012])
        return Knob(jname, qpos, grasp, yaw=qpos)
