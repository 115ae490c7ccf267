"""Recordings on disk round-trip into the same TrajectoryRecord; seeding imports each file once."""

from __future__ import annotations

import numpy as np

from lab.seed import import_recordings
from memory_store.db import MemoryStore
from memory_store.records import load_recording, save_recording
from tests.memory_store.conftest import make_record


def test_recording_round_trips_states_images_and_metadata(tmp_path):
    rng = np.random.default_rng(0)
    rec = make_record(rng, n=5, image=True, scene="kitchen", perturbation="lighting")
    rec.nodes[2].image = None
    rec.is_bridge = True
    back = load_recording(save_recording(tmp_path / "r.npz", rec))
    assert (back.policy, back.instruction, back.skill, back.success, back.is_bridge) == \
        (rec.policy, rec.instruction, rec.skill, rec.success, True)
    assert back.context == rec.context and back.duration_s == rec.duration_s
    for a, b in zip(rec.nodes, back.nodes, strict=True):
        np.testing.assert_allclose(a.robot_state, b.robot_state, rtol=1e-6)
        assert (a.image is None) == (b.image is None) and a.extra == b.extra and a.t == b.t
        if a.image is not None:
            np.testing.assert_array_equal(a.image, b.image)


def test_import_recordings_is_idempotent(tmp_path, bank, text_encoder, visual_encoder):
    rng = np.random.default_rng(1)
    folder = tmp_path / "recordings"
    for i in range(3):
        save_recording(folder / f"{i:03d}.npz", make_record(rng, n=4, image=i == 0))
    with MemoryStore(bank, text_encoder, visual_encoder) as store:
        assert import_recordings(store, folder) == 3
        assert import_recordings(store, folder) == 0
        assert store.counts()["trajectories"] == 3
