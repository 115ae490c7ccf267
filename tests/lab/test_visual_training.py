"""The visual encoder's trainer runs end to end on real LIBERO frames (tiny mode)."""

from __future__ import annotations

import json

import numpy as np
import pytest


@pytest.mark.slow
@pytest.mark.sim
def test_tiny_training_renders_libero_frames_and_writes_loadable_weights(tmp_path, monkeypatch):
    import torch

    from lab.train.visual_encoder import train
    from memory_store.encoders import SceneCNNEncoder

    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path / "home"))
    out = tmp_path / "cnn.pt"
    assert train(tiny=True, seed=0, out=str(out)) == 0
    meta = json.loads(torch.load(out, map_location="cpu", weights_only=True)["meta"])
    assert meta["tiny"] and meta["frames"] == 24
    enc = SceneCNNEncoder(out)
    v = enc.encode([np.zeros((128, 128, 3), np.uint8)])
    assert v.shape == (1, 128)
    # Rendering is cached: a second run with the same seed gives the same weights.
    out2 = tmp_path / "cnn2.pt"
    assert train(tiny=True, seed=0, out=str(out2)) == 0
    a = torch.load(out, weights_only=True)["state_dict"]
    b = torch.load(out2, weights_only=True)["state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)
