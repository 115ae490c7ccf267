"""The layout descriptor keeps where the edges are (viewpoint) and drops global brightness."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput
from memory_store.encoders_layout import LayoutEncoder


def _scene(shift: int = 0) -> np.ndarray:
    """A frame with edges in several orientations; ``shift`` moves the whole view (a moved camera)."""
    x, y = np.meshgrid(np.arange(96 + 16), np.arange(96 + 16))
    g = 110 + 50 * np.sin(x / 7.0) * np.cos(y / 11.0)
    g[30:60, 20:40] = 220
    g[70:80, 50:100] = 30
    g = g[8 + shift:8 + shift + 96, 8 + shift:8 + shift + 96]
    return np.repeat(g.clip(0, 255)[..., None], 3, axis=2).astype(np.uint8)


def test_rows_are_unit_norm_deterministic_and_sized_by_the_grid() -> None:
    enc = LayoutEncoder(cells=8, orientations=8)
    v = enc.encode([_scene(), _scene(3)])
    assert v.shape == (2, enc.dim) == (2, 512) and v.dtype == np.float32
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-5)
    assert np.array_equal(v, enc.encode([_scene(), _scene(3)]))
    assert enc.version == LayoutEncoder(8, 8).version != LayoutEncoder(4, 8).version


def test_a_brightness_change_keeps_the_layout_a_viewpoint_shift_does_not() -> None:
    enc = LayoutEncoder()
    base = enc.describe(_scene())
    brighter = enc.describe((_scene().astype(float) * 1.3).clip(0, 255).astype(np.uint8))
    moved = enc.describe(_scene(shift=6))
    assert float(base @ brighter) > 0.97
    assert float(base @ moved) < float(base @ brighter) - 0.15


def test_a_flat_frame_has_no_layout_and_tiny_frames_are_refused() -> None:
    enc = LayoutEncoder()
    assert not enc.describe(np.full((64, 64, 3), 128, np.uint8)).any()
    with pytest.raises(InvalidInput, match="too small"):
        enc.describe(np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(InvalidInput):
        LayoutEncoder(cells=0)
    assert enc.encode([]).shape == (0, enc.dim)
