"""Vertex clustering keeps coarse shape and drops sub-cell triangles."""

from __future__ import annotations

import numpy as np

from sim.meshlod import cluster_corners


def _grid_mesh(n: int, size: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """A flat n x n square of 2(n-1)^2 triangles, ``size`` metres wide."""
    xs = np.linspace(0, size, n)
    verts = np.array([[x, y, 0.0] for y in xs for x in xs])
    faces = []
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i
            faces += [[a, a + 1, a + n], [a + 1, a + n + 1, a + n]]
    return verts, np.array(faces)


def test_fine_cells_keep_every_face():
    verts, faces = _grid_mesh(11)  # 1 cm spacing
    keep, remapped, uv = cluster_corners(verts, faces, cell=0.001)
    assert len(keep) == len(faces) and uv is None
    np.testing.assert_array_equal(remapped, faces)


def test_coarse_cells_drop_faces_and_use_only_existing_vertices():
    verts, faces = _grid_mesh(41)  # 2.5 mm spacing, 3200 faces
    keep, remapped, _ = cluster_corners(verts, faces, cell=0.01)
    assert 50 < len(keep) < len(faces) / 4
    assert remapped.min() >= 0 and remapped.max() < len(verts)
    # no degenerate and no duplicate triangles survive
    assert np.all((remapped[:, 0] != remapped[:, 1]) & (remapped[:, 1] != remapped[:, 2])
                  & (remapped[:, 0] != remapped[:, 2]))
    assert len(np.unique(np.sort(remapped, axis=1), axis=0)) == len(remapped)
    # the simplified square still spans the whole square
    used = verts[np.unique(remapped)]
    assert used[:, 0].min() == 0.0 and used[:, 0].max() > 0.09


def test_corners_merge_only_within_one_texture_cell():
    verts, faces = _grid_mesh(21)  # 5 mm spacing
    # a seam at x = 0.05: texture u jumps from 0.1 to 0.9 there
    uv = np.stack([np.where(verts[:, 0] < 0.05, verts[:, 0], 0.9 + (verts[:, 0] - 0.05)), verts[:, 1]], axis=1)
    keep, remapped, tex = cluster_corners(verts, faces, cell=0.02, uv=uv, face_uv=faces, uv_cell=0.25)
    assert tex is not None and 0 < len(keep) < len(faces)
    # a corner's new texture coordinate lies in the same UV cell as its original one: no seam is crossed
    np.testing.assert_array_equal(np.floor(uv[tex] / 0.25), np.floor(uv[faces[keep]] / 0.25))
    np.testing.assert_array_equal(remapped.shape, tex.shape)
