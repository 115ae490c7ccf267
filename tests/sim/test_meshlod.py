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


def _mesh_model(n: int = 21):
    """A MuJoCo model of one grid mesh (2(n-1)^2 faces, 5 mm apart), bent so that it has a volume."""
    import mujoco

    verts, faces = _grid_mesh(n)
    verts[:, 2] = 2.0 * verts[:, 0] * verts[:, 1]
    xml = f"""<mujoco><asset><mesh name="grid" vertex="{' '.join(map(str, verts.reshape(-1)))}"
        face="{' '.join(map(str, faces.reshape(-1)))}"/></asset>
        <worldbody><geom type="mesh" mesh="grid"/></worldbody></mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def _simplified(monkeypatch, cache_dir):
    from sim import meshlod

    monkeypatch.setenv("ROBOHARNESS_CACHE", str(cache_dir))
    monkeypatch.setattr(meshlod, "_CACHE", {})  # as a fresh process finds it
    model = _mesh_model()
    meshlod.simplify_in_place(model, cell=0.02)
    return model


def test_a_later_process_reads_the_simplification_an_earlier_one_stored(monkeypatch, tmp_path):
    from sim import meshlod

    first = _simplified(monkeypatch, tmp_path)
    (stored,) = (tmp_path / "meshlod").glob("*.npz")
    assert meshlod.ALGORITHM in stored.name
    calls = []
    monkeypatch.setattr(meshlod, "cluster_corners", lambda *a, **k: calls.append(a))
    again = _simplified(monkeypatch, tmp_path)
    assert calls == []  # read, not computed
    assert again.mesh_facenum[0] == first.mesh_facenum[0] < len(_grid_mesh(21)[1])
    np.testing.assert_array_equal(again.mesh_face, first.mesh_face)


def test_a_damaged_or_foreign_cache_file_is_computed_again_and_replaced(monkeypatch, tmp_path):
    reference = _simplified(monkeypatch, tmp_path / "clean")
    (stored,) = (tmp_path / "clean" / "meshlod").glob("*.npz")
    for damage in (b"not a numpy file", None):
        target = tmp_path / "damaged" / "meshlod" / stored.name
        target.parent.mkdir(parents=True, exist_ok=True)
        if damage is None:  # a well-formed file whose indices cannot belong to this mesh
            np.savez(target, keep=np.array([10**6]), vert=np.zeros((1, 3), dtype=np.int64),
                     texcoord=np.zeros((0, 3), dtype=np.int64))
        else:
            target.write_bytes(damage)
        model = _simplified(monkeypatch, tmp_path / "damaged")
        np.testing.assert_array_equal(model.mesh_face, reference.mesh_face)
        with np.load(target) as f:
            assert len(f["keep"]) == reference.mesh_facenum[0]  # replaced by the computed one
