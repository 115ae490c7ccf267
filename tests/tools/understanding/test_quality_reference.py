"""Input quality against a camera's own nominal frames: a lighting change the absolute metrics miss."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput
from tools.understanding.quality import (
    MIN_REFERENCE_FRAMES,
    PhotometricReference,
    QualityConfig,
    assess,
    photometric_features,
)


def _frame(seed: int) -> np.ndarray:
    """A colour tabletop-like frame with seed-dependent small motion (the arm moving)."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(64), np.arange(64))
    base = 100 + 35 * np.sin(x / 5.0) * np.cos(y / 7.0) + 25 * (y / 64)
    img = np.stack([base * 1.05, base, base * 0.9], axis=-1)
    r, c = rng.integers(8, 48, size=2)
    img[r:r + 8, c:c + 8] = (40, 60, 200)
    return img.clip(0, 255).astype(np.uint8)


def _relit(img: np.ndarray, gain: float, tint: tuple[float, float, float]) -> np.ndarray:
    return (img.astype(float) * gain * np.asarray(tint)).clip(0, 255).astype(np.uint8)


@pytest.fixture(scope="module")
def reference() -> PhotometricReference:
    return PhotometricReference.from_images([_frame(s) for s in range(12)])


def test_a_brighter_retinted_frame_is_flagged_only_against_the_reference(reference) -> None:
    nominal, relit = _frame(100), _relit(_frame(100), 1.25, (1.1, 1.0, 0.85))
    _, _, abs_nominal = assess(nominal)
    _, _, abs_relit = assess(relit)
    # Why a reference is needed: absolutely, the brighter frame looks at least as good.
    assert abs_relit >= abs_nominal - 0.02
    raw_n, comp_n, ref_nominal = assess(nominal, reference=reference)
    raw_r, comp_r, ref_relit = assess(relit, reference=reference)
    assert comp_n["reference"] > 0.8 > 0.2 > comp_r["reference"]
    assert ref_relit < ref_nominal - 0.2
    assert raw_r["z_log_mean_red"] > raw_r["z_log_mean_blue"] + 3  # signed, per channel: a warmer light
    assert raw_r["reference_z_max"] > 3 * raw_n["reference_z_max"]
    assert raw_n["reference_frames"] == 12


def test_a_darker_frame_shifts_every_channel_down(reference) -> None:
    raw, _, _ = assess(_relit(_frame(101), 0.7, (1.0, 1.0, 1.0)), reference=reference)
    assert all(raw[f"z_log_mean_{c}"] < -3 for c in ("red", "green", "blue"))


def test_the_spread_floor_keeps_rendering_jitter_from_alarming() -> None:
    same = [_frame(0)] * 5  # zero spread
    ref = PhotometricReference.from_images(same)
    jitter = (_frame(0).astype(int) + 1).clip(0, 255).astype(np.uint8)  # one grey level brighter
    raw, comp, _ = assess(jitter, QualityConfig(reference_floor=0.01), reference=ref)
    assert raw["reference_z_max"] < 1.5 and comp["reference"] > 0.9


def test_without_a_reference_the_score_has_no_reference_component() -> None:
    raw, comp, _ = assess(_frame(0))
    assert "reference" not in comp and "reference_z_max" not in raw


def test_a_reference_needs_enough_colour_frames() -> None:
    with pytest.raises(InvalidInput, match="needs >="):
        PhotometricReference.from_images([_frame(0)] * (MIN_REFERENCE_FRAMES - 1))
    with pytest.raises(InvalidInput, match="colour"):
        photometric_features(np.zeros((32, 32), np.uint8))
