"""The dev/test split: which starts belong where, and that asking across the line is refused."""

from __future__ import annotations

import pytest

from core.errors import InvalidInput
from core.split import assert_dev, init_state_split, libero_states, sampled_seeds, seed_split


def test_libero_initial_states_split_at_25():
    assert [init_state_split(k) for k in (0, 24, 25, 49)] == ["dev", "dev", "test", "test"]
    assert libero_states("dev") == list(range(25)) and libero_states("test") == list(range(25, 50))
    assert libero_states("test", 5) == [25, 26, 27, 28, 29]
    with pytest.raises(InvalidInput):
        init_state_split(50)


def test_sampled_suites_split_at_seed_1000():
    assert seed_split(999) == "dev" and seed_split(1000) == "test"
    assert sampled_seeds("test", 3) == [1000, 1001, 1002] and sampled_seeds("dev", 2, start=5) == [5, 6]


def test_asking_for_more_than_a_split_holds_is_refused():
    with pytest.raises(InvalidInput, match="25 initial states"):
        libero_states("dev", 26)
    with pytest.raises(InvalidInput, match="dev split"):
        sampled_seeds("dev", 2, start=999)
    with pytest.raises(InvalidInput, match="split must be one of"):
        libero_states("train")  # type: ignore[arg-type]


def test_anything_that_learns_refuses_test_starts():
    assert_dev([0, 3, 24], "init_state")
    with pytest.raises(InvalidInput, match="test init_states"):
        assert_dev([3, 30], "init_state")
    with pytest.raises(InvalidInput, match="test seeds"):
        assert_dev([1, 1001], "seed")
