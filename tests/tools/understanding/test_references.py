"""The visual-context shortlist: the layout stage looks at the scene-CNN's nearest nodes only."""

from __future__ import annotations

import numpy as np

from tools.understanding.references import shortlist


def test_shortlist_keeps_the_cnn_nearest_in_memory_order() -> None:
    rng = np.random.default_rng(0)
    refs = rng.normal(size=(50, 8))
    refs /= np.linalg.norm(refs, axis=1, keepdims=True)
    q = refs[17] + 0.01 * rng.normal(size=8)
    keep = shortlist(q, refs, 5)
    assert len(keep) == 5 and 17 in keep and list(keep) == sorted(keep)
    cos = refs @ q
    assert cos[keep].min() >= np.sort(cos)[-5]


def test_a_small_memory_is_compared_whole() -> None:
    refs = np.eye(4)
    assert list(shortlist(np.ones(4), refs, 64)) == [0, 1, 2, 3]
    assert len(shortlist(np.ones(4), np.zeros((0, 4)), 64)) == 0
