"""Render-only level of detail: fewer mesh triangles for the software renderer.

A LIBERO scene holds ~240k visual triangles (an 11 cm bowl alone has 42k), and on Mesa's CPU
renderer the frame time grows with the triangle count. A 128x128 agent-view pixel covers about
1 cm of the table, so triangles much smaller than that cannot be seen. ``simplified_copy`` makes a
copy of the model for rendering only, with each untextured mesh reduced by vertex clustering: vertices in one
grid cell of ``cell`` metres collapse onto one of them, and faces that become degenerate or
duplicate are dropped. Only face lists shrink — the vertices, normals and texture coordinates are
the original ones — so the copy stays structurally identical to the physics model and can render
the physics model's ``MjData`` directly. Physics never sees the copy.
"""

from __future__ import annotations

import copy
import hashlib
from typing import Any

import numpy as np

DEFAULT_CELL = 0.005  # m: half an agent-view pixel at 128x128
# (mesh hash, cell) -> (indices of the faces kept, their remapped vertices): meshes repeat across sessions
_CACHE: dict[tuple[str, float], tuple[np.ndarray, np.ndarray]] = {}


def cluster_faces(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering. Returns (indices of the kept faces, their remapped vertex indices)."""
    if len(faces) == 0 or cell <= 0:
        return np.arange(len(faces)), faces
    grid = np.floor((vertices - vertices.min(axis=0)) / cell).astype(np.int64)
    span = grid.max(axis=0) + 1
    key = grid[:, 0] + span[0] * (grid[:, 1] + span[1] * grid[:, 2])
    _, cluster = np.unique(key, return_inverse=True)
    cluster = cluster.reshape(-1)
    order = np.argsort(cluster, kind="stable")
    first = np.r_[True, cluster[order][1:] != cluster[order][:-1]]
    rep = np.empty(cluster.max() + 1, dtype=np.int64)
    rep[cluster[order][first]] = order[first]  # each cluster is represented by its first vertex
    remapped = rep[cluster[faces]]
    ok = ((remapped[:, 0] != remapped[:, 1]) & (remapped[:, 1] != remapped[:, 2])
          & (remapped[:, 0] != remapped[:, 2]))
    candidates = np.flatnonzero(ok)
    _, unique = np.unique(np.sort(remapped[candidates], axis=1), axis=0, return_index=True)
    keep = candidates[np.sort(unique)]
    return keep, remapped[keep]


def textured_meshes(model: Any) -> set[int]:
    """Meshes drawn with a texture: moving their vertices would smear the texture, so they keep
    full detail (they are the task objects a policy looks at; the arm and its mount are untextured)."""
    out = set()
    for g in range(model.ngeom):
        mat = model.geom_matid[g]
        if model.geom_dataid[g] >= 0 and model.geom_type[g] == 7 and mat >= 0 and (model.mat_texid[mat] >= 0).any():
            out.add(int(model.geom_dataid[g]))
    return out


def simplify_in_place(model: Any, cell: float = DEFAULT_CELL, include_textured: bool = False) -> tuple[int, int]:
    """Shrink the face lists of the untextured meshes in ``model`` (a render-only copy!).
    Returns (faces before, after)."""
    before = int(model.mesh_facenum.sum())
    skip = textured_meshes(model) if not include_textured else set()
    for m in range(model.nmesh):
        if m in skip:
            continue
        adr, num = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
        vadr, vnum = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
        if num < 64:
            continue
        faces = np.asarray(model.mesh_face[adr:adr + num], dtype=np.int64)
        verts = np.asarray(model.mesh_vert[vadr:vadr + vnum], dtype=np.float64)
        digest = hashlib.sha1(faces.tobytes() + verts.tobytes()).hexdigest()
        cached = _CACHE.get((digest, cell))
        if cached is None:
            cached = _CACHE[(digest, cell)] = cluster_faces(verts, faces, cell)
        keep, remapped = cached
        k = len(keep)
        # Kept faces keep their original per-corner normals and texture coordinates (measured: closer
        # to the full-detail image than taking the new vertex's own normal).
        normals = model.mesh_facenormal[adr:adr + num][keep].copy()
        texcoords = model.mesh_facetexcoord[adr:adr + num][keep].copy()
        model.mesh_face[adr:adr + k] = remapped
        model.mesh_facenormal[adr:adr + k] = normals
        model.mesh_facetexcoord[adr:adr + k] = texcoords
        model.mesh_facenum[m] = k
    return before, int(model.mesh_facenum.sum())


def simplified_copy(model: Any, cell: float = DEFAULT_CELL) -> Any:
    """A render-only deep copy of ``model`` with simplified meshes."""
    render_model = copy.deepcopy(model)
    simplify_in_place(render_model, cell)
    return render_model
