"""Render-only level of detail: fewer mesh triangles for the software renderer.

A LIBERO scene holds ~240k visual triangles (an 11 cm bowl alone has 42k), and on Mesa's CPU
renderer the frame time grows with the triangle count. A 128x128 agent-view pixel covers about
1 cm of the table, so triangles much smaller than that cannot be seen. ``simplified_copy`` makes a
copy of the model for rendering only, with each mesh reduced by clustering its face corners: corners
whose vertex falls in one grid cell (``cell`` metres) — and, on textured meshes, whose texture
coordinate falls in one UV cell, so that texture seams never merge — collapse onto one of them;
faces that become degenerate or duplicate are dropped. Only face lists shrink (the vertex, normal
and texture-coordinate arrays are the original ones), so the copy stays structurally identical to
the physics model and draws the physics model's ``MjData`` directly. Physics never sees the copy.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import logging
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from core.paths import cache_home

DEFAULT_CELL = 0.005  # m, untextured meshes (the arm, its mount): half an agent-view pixel at 128x128
TEXTURED_CELL = 0.003  # m, textured task objects, which the wrist camera sees up close
UV_CELL = 0.02  # texture-coordinate cell on textured meshes
MIN_FACES = 64  # smaller meshes are left alone
# (mesh hash, cells) -> (kept face indices, new corner vertices, new corner texcoords); meshes repeat
# across sessions of one process, and across processes through the files of _stored/_store
_CACHE: dict[tuple[str, float, float], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
# Part of every stored file's name: change it whenever cluster_corners would give another result.
ALGORITHM = "cluster-corners-1"
log = logging.getLogger(__name__)


def cluster_corners(vertices: np.ndarray, faces: np.ndarray, cell: float, uv: np.ndarray | None = None,
                    face_uv: np.ndarray | None = None, uv_cell: float = UV_CELL
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Cluster face corners on a grid. Returns (indices of the kept faces, their (k, 3) vertex
    indices, their (k, 3) texcoord indices or None). Each corner takes the vertex and texture
    coordinate of its cluster's first corner, so position and texture stay consistent."""
    corner_v = faces.reshape(-1)
    keys = [np.floor((vertices[corner_v] - vertices.min(axis=0)) / cell).astype(np.int64)]
    corner_t = None
    if uv is not None and face_uv is not None:
        corner_t = face_uv.reshape(-1)
        keys.append(np.floor(uv[corner_t] / uv_cell).astype(np.int64))
    _, cluster = np.unique(np.concatenate(keys, axis=1), axis=0, return_inverse=True)
    cluster = cluster.reshape(-1)
    order = np.argsort(cluster, kind="stable")
    first = np.r_[True, cluster[order][1:] != cluster[order][:-1]]
    rep = np.empty(cluster.max() + 1, dtype=np.int64)
    rep[cluster[order][first]] = order[first]
    fc = cluster.reshape(-1, 3)
    ok = (fc[:, 0] != fc[:, 1]) & (fc[:, 1] != fc[:, 2]) & (fc[:, 0] != fc[:, 2])
    candidates = np.flatnonzero(ok)
    _, unique = np.unique(np.sort(fc[candidates], axis=1), axis=0, return_index=True)
    keep = candidates[np.sort(unique)]
    rep_corner = rep[fc[keep]]
    return keep, corner_v[rep_corner], (None if corner_t is None else corner_t[rep_corner])


def textured_meshes(model: Any) -> set[int]:
    """Meshes drawn with a texture (and having texture coordinates)."""
    out = set()
    for g in range(model.ngeom):
        mesh, mat = model.geom_dataid[g], model.geom_matid[g]
        if (model.geom_type[g] == 7 and mesh >= 0 and mat >= 0 and (model.mat_texid[mat] >= 0).any()
                and model.mesh_texcoordnum[mesh] > 0):
            out.add(int(mesh))
    return out


def simplify_in_place(model: Any, cell: float = DEFAULT_CELL, textured_cell: float = TEXTURED_CELL
                      ) -> tuple[int, int]:
    """Shrink the face lists of ``model``'s meshes (a render-only copy!). Returns (faces before, after)."""
    before = int(model.mesh_facenum.sum())
    textured = textured_meshes(model)
    for m in range(model.nmesh):
        adr, num = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
        if num < MIN_FACES:
            continue
        vadr, vnum = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
        faces = np.asarray(model.mesh_face[adr:adr + num], dtype=np.int64)
        verts = np.asarray(model.mesh_vert[vadr:vadr + vnum], dtype=np.float64)
        face_uv = uv = None
        c = cell
        if m in textured:
            tadr, tnum = int(model.mesh_texcoordadr[m]), int(model.mesh_texcoordnum[m])
            uv = np.asarray(model.mesh_texcoord[tadr:tadr + tnum], dtype=np.float64)
            face_uv = np.asarray(model.mesh_facetexcoord[adr:adr + num], dtype=np.int64)
            c = textured_cell
        digest = hashlib.sha1(faces.tobytes() + verts.tobytes() + (b"" if uv is None else uv.tobytes())
                              + (b"" if face_uv is None else face_uv.tobytes())).hexdigest()
        key = (digest, c, UV_CELL if uv is not None else 0.0)
        cached = _CACHE.get(key) or _stored(key, num, vnum, uv is not None)
        if cached is None:
            keep, new_v, new_t = cluster_corners(verts, faces, c, uv, face_uv)
            cached = (keep, new_v, new_t if new_t is not None else np.zeros((0, 3), dtype=np.int64))
            _store(key, cached)
        _CACHE[key] = cached
        keep, new_v, new_t = cached
        k = len(keep)
        # Kept faces keep their own corner normals (measured: closer to full detail than the
        # representative's normal); texture coordinates follow the representative corner.
        normals = model.mesh_facenormal[adr:adr + num][keep].copy()
        texcoords = new_t if m in textured else model.mesh_facetexcoord[adr:adr + num][keep].copy()
        model.mesh_face[adr:adr + k] = new_v
        model.mesh_facenormal[adr:adr + k] = normals
        model.mesh_facetexcoord[adr:adr + k] = texcoords
        model.mesh_facenum[m] = k
    return before, int(model.mesh_facenum.sum())


def _path(key: tuple[str, float, float]) -> Path:
    digest, cell, uv_cell = key
    return cache_home() / "meshlod" / f"{digest}-{cell:g}-{uv_cell:g}-{ALGORITHM}.npz"


def _stored(key: tuple[str, float, float], faces: int, verts: int, textured: bool
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """A simplification an earlier process stored for this mesh, if one is there and fits the mesh (a
    file that does not is ignored, and computed again): clustering a scene's meshes costs seconds."""
    path = _path(key)
    try:
        with np.load(path) as f:
            keep, new_v, new_t = f["keep"], f["vert"], f["texcoord"]
    except FileNotFoundError:
        return None
    except Exception as exc:  # a truncated or foreign file: recompute, and overwrite it
        log.warning("ignoring the mesh simplification cached at %s: %s", path, exc)
        return None
    ok = (keep.ndim == 1 and new_v.shape == (len(keep), 3) and len(keep) <= faces
          and (len(keep) == 0 or (keep.min() >= 0 and keep.max() < faces and new_v.min() >= 0 and new_v.max() < verts))
          and (new_t.shape == (len(keep), 3) if textured else new_t.shape == (0, 3)))
    if not ok:
        log.warning("ignoring the mesh simplification cached at %s: it does not fit the mesh", path)
        return None
    return keep.astype(np.int64), new_v.astype(np.int64), new_t.astype(np.int64)


def _store(key: tuple[str, float, float], value: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    """Write a simplification for later processes, whole or not at all (a temporary file renamed into
    place); a cache that cannot be written only costs the next process the time to recompute."""
    path = _path(key)
    tmp: str | None = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".partial")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, keep=value[0], vert=value[1], texcoord=value[2])
        os.replace(tmp, path)
    except OSError as exc:
        log.warning("could not cache a mesh simplification under %s: %s", path.parent, exc)
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def simplified_copy(model: Any, cell: float = DEFAULT_CELL) -> Any:
    """A render-only deep copy of ``model`` with simplified meshes."""
    render_model = copy.deepcopy(model)
    simplify_in_place(render_model, cell)
    return render_model
