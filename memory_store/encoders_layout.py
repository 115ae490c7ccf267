"""A training-free layout descriptor for camera frames: where the edges are, and which way they run.

Why it exists: the shipped scene CNN is trained to recognise *which scene* a frame shows whatever
the lighting and a jittered camera (``visual_training``): its pooled 128-d embedding is deliberately
blind to a moved camera (measured: a 6 cm / ~6° viewpoint change moves its cosine by as little as
nominal arm motion does). The visual-context check must see exactly that change, so it pairs the
CNN with this descriptor, which keeps the image's spatial layout.

The descriptor is a histogram of oriented gradients (Dalal & Triggs, 2005) on a coarse grid:
``cells x cells`` cells, ``orientations`` unsigned orientation bins, each cell's histogram weighted
by gradient magnitude and normalised by its own energy (so a global brightness or contrast change
cancels, a shifted or rotated viewpoint does not). The whole vector is centred and scaled to unit
norm, so the inner product of two descriptors is their correlation.

It is deterministic and has no weights; its version names its configuration. It implements the
memory ``Encoder`` protocol (kind "visual") so it can be stored or compared like any other.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from core.errors import InvalidInput

_LUMA = np.array([0.299, 0.587, 0.114])


class LayoutEncoder:
    """Grid of magnitude-weighted, per-cell-normalised gradient-orientation histograms (unit norm)."""

    kind = "visual"
    name = "roboharness-hog-layout"

    def __init__(self, cells: int = 8, orientations: int = 8, cell_floor: float = 0.05) -> None:
        if cells < 1 or orientations < 2:
            raise InvalidInput("a layout descriptor needs >= 1 cell per side and >= 2 orientations", field="cells")
        self.cells = int(cells)
        self.orientations = int(orientations)
        # A cell whose gradient energy is this fraction of the image's mean cell energy or less
        # (flat table, sky of a wall) is damped instead of having its noise amplified to unit length.
        self.cell_floor = float(cell_floor)
        self.dim = self.cells * self.cells * self.orientations
        self.version = f"c{self.cells}-o{self.orientations}-f{self.cell_floor:g}-v1"

    def describe(self, image: np.ndarray) -> np.ndarray:
        """One HxWx3 uint8 (or HxW grey) frame -> (dim,) float32 descriptor of unit norm."""
        img = np.asarray(image, dtype=np.float64)
        if img.ndim == 3 and img.shape[2] == 3:
            g = img @ _LUMA
        elif img.ndim == 2:
            g = img
        else:
            raise InvalidInput(f"image must be HxWx3 or HxW, got shape {img.shape}", field="image")
        h, w = g.shape
        if h < 2 * self.cells or w < 2 * self.cells:
            raise InvalidInput(f"image {g.shape} too small for a {self.cells}x{self.cells} layout grid",
                               field="image")
        gx = np.zeros_like(g)
        gy = np.zeros_like(g)
        gx[:, 1:-1] = g[:, 2:] - g[:, :-2]
        gy[1:-1] = g[2:] - g[:-2]
        mag = np.hypot(gx, gy)
        angle = np.mod(np.arctan2(gy, gx), np.pi)  # unsigned: an edge is the same edge either way lit
        bins = np.minimum((angle * (self.orientations / np.pi)).astype(np.int64), self.orientations - 1)
        rows = np.linspace(0, h, self.cells + 1).astype(np.int64)[:-1]
        cols = np.linspace(0, w, self.cells + 1).astype(np.int64)[:-1]
        hist = np.empty((self.cells, self.cells, self.orientations))
        for k in range(self.orientations):
            m = np.where(bins == k, mag, 0.0)
            hist[..., k] = np.add.reduceat(np.add.reduceat(m, rows, axis=0), cols, axis=1)
        energy = np.linalg.norm(hist, axis=-1, keepdims=True)
        hist = hist / (energy + self.cell_floor * float(energy.mean()) + 1e-9)
        v = hist.reshape(-1)
        v = v - v.mean()
        norm = float(np.linalg.norm(v))
        return (v / norm if norm > 0 else v).astype(np.float32)

    def encode(self, items: Sequence[np.ndarray]) -> np.ndarray:
        """(N, dim) float32 rows of unit norm (a flat image gives a zero row: it has no layout)."""
        if len(items) == 0:
            return np.zeros((0, self.dim), dtype=np.float32)
        return np.stack([self.describe(im) for im in items])
