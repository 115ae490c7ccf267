"""Copying a bank between backends: the same rows and ids, the same answers; once only; never into a
bank that already holds trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import StoreError
from memory_store.copy import copy_bank
from memory_store.db import MemoryStore
from tests.memory_store.conftest import SYN_TEXT, SYN_VIS, make_record


def _fill(location: str, rng: np.random.Generator) -> None:
    with MemoryStore(location, SYN_TEXT, SYN_VIS) as store:
        for i in range(6):
            name = f"task {i % 3}"
            rec = make_record(rng, policy=("tamp", "bc")[i % 2], instruction=name, n=5 + i, success=i != 4,
                              image=i == 0, scene=f"s{i % 2}")
            store.add_trajectory(rec, text_embeddings={name: rng.normal(size=SYN_TEXT.dim)},
                                 visual_embeddings=rng.normal(size=(5 + i, SYN_VIS.dim)))
        store.set_meta("note", "kept")


@pytest.mark.parametrize("direction", ["sqlite_to_postgresql", "postgresql_to_sqlite"])
def test_a_copied_bank_is_the_same_bank(direction, tmp_path, pg_cluster):
    sqlite, pg = str(tmp_path / "m.sqlite"), pg_cluster.new_bank_url()
    src, dst = (sqlite, pg) if direction.startswith("sqlite") else (pg, sqlite)
    rng = np.random.default_rng(0)
    _fill(src, rng)
    assert copy_bank(src, dst) == 6
    assert copy_bank(src, dst) == 0  # done once: a resumed evaluation does not copy again
    q = rng.normal(size=SYN_TEXT.dim)
    with MemoryStore(src, SYN_TEXT, SYN_VIS) as a, MemoryStore(dst, SYN_TEXT, SYN_VIS) as b:
        assert a.counts() == b.counts() and b.integrity()["ok"]
        assert [t.to_dict() for t in a.list_trajectories()] == [t.to_dict() for t in b.list_trajectories()]
        assert [s.to_dict() for s in a.statistics(group_by=("policy", "scene"))] == [
            s.to_dict() for s in b.statistics(group_by=("policy", "scene"))]
        assert a.retrieve("", text_embedding=q, k_vis=20) == b.retrieve("", text_embedding=q, k_vis=20)
        np.testing.assert_array_equal(a.get_image(1), b.get_image(1))
        assert b.get_meta("note") == "kept"
        # the destination goes on from where the copy ends
        tid = b.add_trajectory(make_record(rng, instruction="task 9", n=3), text_embeddings={"task 9": q},
                               visual_embeddings=rng.normal(size=(3, SYN_VIS.dim)))
        assert tid == 7 and b.integrity()["ok"]


def test_a_bank_is_never_copied_into_one_that_holds_trajectories(tmp_path, pg_cluster):
    rng = np.random.default_rng(1)
    src, dst = str(tmp_path / "m.sqlite"), pg_cluster.new_bank_url()
    _fill(src, rng)
    _fill(dst, rng)
    with pytest.raises(StoreError, match="already holds trajectories"):
        copy_bank(src, dst)
    with MemoryStore(dst, SYN_TEXT, SYN_VIS) as b:
        assert b.counts()["trajectories"] == 6
