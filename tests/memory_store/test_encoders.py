"""Encoders: real MiniLM, the shipped CNN, the weighted-sum combination of the foundation plugin."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.errors import InvalidInput, StoreError
from memory_store.encoders import FoundationVisualEncoder, combine_embeddings, default_visual_encoder


def test_minilm_gives_unit_384d_vectors_that_rank_paraphrases_first(text_encoder):
    v = text_encoder.encode(["put the bowl on the plate", "place the bowl onto the plate", "turn on the stove"])
    assert v.shape == (3, 384) and v.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-5)
    assert v[0] @ v[1] > 0.8 > v[0] @ v[2]
    assert text_encoder.name == "all-MiniLM-L6-v2" and text_encoder.version.startswith("gt-")


def test_minilm_cache_returns_identical_vectors(text_encoder):
    a = text_encoder.encode(["open the top drawer"])
    b = text_encoder.encode(["open the top drawer", "open the top drawer"])
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(b[0], b[1])


def test_cnn_is_deterministic_unit_norm_and_its_version_is_the_weights_hash(visual_encoder):
    import hashlib

    rng = np.random.default_rng(0)
    imgs = [rng.integers(0, 255, (128, 128, 3), dtype=np.uint8) for _ in range(3)]
    a, b = visual_encoder.encode(imgs), visual_encoder.encode(imgs[::-1])[::-1]
    assert a.shape == (3, 128)
    np.testing.assert_allclose(a, b, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0, atol=1e-5)
    assert visual_encoder.version == hashlib.sha256(visual_encoder.path.read_bytes()).hexdigest()[:12]


def test_shipped_weights_are_small_and_were_validated_on_held_out_libero_frames(visual_encoder):
    import torch

    assert visual_encoder.path.stat().st_size < 2 * 1024 * 1024
    meta = json.loads(torch.load(visual_encoder.path, map_location="cpu", weights_only=True)["meta"])
    assert not meta["tiny"] and len(meta["scenes"]) >= 6
    assert meta["held_out_accuracy"] >= 0.9
    assert meta["held_out_mean_cos_same_scene"] > meta["held_out_mean_cos_other_scene"] + 0.3


def test_combined_embedding_inner_product_is_the_weighted_sum_of_cosines():
    rng = np.random.default_rng(1)
    sig_a, sig_b = rng.normal(size=(5, 768)), rng.normal(size=(5, 768))
    dino_a, dino_b = rng.normal(size=(5, 1024)), rng.normal(size=(5, 1024))

    def cos(x, y):
        return np.sum(x * y, axis=1) / np.linalg.norm(x, axis=1) / np.linalg.norm(y, axis=1)

    for w in ((0.5, 0.5), (0.8, 0.2), (3.0, 1.0), (1.0, 0.0)):
        ca, cb = combine_embeddings([sig_a, dino_a], w), combine_embeddings([sig_b, dino_b], w)
        wn = np.asarray(w) / sum(w)
        np.testing.assert_allclose(np.sum(ca * cb, axis=1), wn[0] * cos(sig_a, sig_b) + wn[1] * cos(dino_a, dino_b),
                                   atol=1e-5)
        np.testing.assert_allclose(np.linalg.norm(ca, axis=1), 1.0, atol=1e-5)
    with pytest.raises(InvalidInput):
        combine_embeddings([sig_a, dino_a], (1.0, -1.0))


def test_foundation_plugin_without_local_models_fails_clearly(tmp_path, monkeypatch):
    with pytest.raises(StoreError, match="config.json missing"):
        FoundationVisualEncoder(tmp_path / "siglip2", tmp_path / "dinov2")
    monkeypatch.setenv("ROBOHARNESS_VISUAL_ENCODER", "foundation")
    monkeypatch.setenv("ROBOHARNESS_SIGLIP2_DIR", str(tmp_path / "nothing"))
    with pytest.raises(StoreError, match="ROBOHARNESS_SIGLIP2_DIR"):
        default_visual_encoder()
    monkeypatch.setenv("ROBOHARNESS_VISUAL_ENCODER", "clip")
    with pytest.raises(InvalidInput):
        default_visual_encoder()
