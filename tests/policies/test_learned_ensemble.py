"""The temporal ensemble both learned clones act through (policies/learned/ensemble.py)."""

from __future__ import annotations

import numpy as np

from policies.learned.ensemble import ensemble_step


def _chunk(value: float, gripper: float = 0.3, n: int = 3) -> np.ndarray:
    c = np.full((n, 7), value)
    c[:, 6] = gripper
    return c


def test_the_first_step_is_the_first_chunks_first_action_with_a_binary_gripper():
    action, live = ensemble_step([], 0, _chunk(0.2, gripper=-0.1), decay=0.5)
    assert np.allclose(action[:6], 0.2) and action[6] == -1.0 and len(live) == 1


def test_an_older_prediction_of_a_step_weighs_more_than_a_newer_one():
    _, live = ensemble_step([], 0, _chunk(0.0), decay=0.5)
    action, live = ensemble_step(live, 1, _chunk(0.6), decay=0.5)
    w_old, w_new = 1.0, np.exp(-0.5)
    assert np.allclose(action[:6], 0.6 * w_new / (w_old + w_new)) and len(live) == 2


def test_a_chunk_drops_out_once_it_no_longer_covers_the_step_and_actions_stay_in_bounds():
    live: list = []
    for t in range(5):
        action, live = ensemble_step(live, t, _chunk(3.0 if t == 0 else 0.5), decay=0.5)
        assert np.all(np.abs(action) <= 1.0)
    assert [t0 for t0, _ in live] == [2, 3, 4]
    assert np.allclose(action[:6], 0.5)  # the first, out-of-range chunk no longer counts
