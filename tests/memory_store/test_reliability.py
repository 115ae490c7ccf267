"""Crash safety and concurrency with real other processes, on both backends: SIGKILL mid-write, readers
during writes, several writers adding to the same statistics cells at once."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from memory_store.backends import is_postgres_url
from memory_store.db import MemoryStore
from tests.memory_store.conftest import SYN_TEXT, SYN_VIS

ROOT = Path(__file__).resolve().parents[2]


def _spawn(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "tests.memory_store.writer_proc", *args], cwd=ROOT,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONHASHSEED": "0"})


def _read_until(proc: subprocess.Popen, stop: str) -> list[int]:
    committed = []
    for line in proc.stdout:  # bounded: the writer prints `stop` after a fixed number of commits
        line = line.strip()
        if line.startswith("committed "):
            committed.append(int(line.split()[1]))
        if line == stop or (stop.isdigit() and len(committed) >= int(stop)):
            return committed
    raise AssertionError(f"writer exited before {stop!r} (rc={proc.wait()})")


def _kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    proc.stdout.close()
    proc.stdin.close()


def _assert_intact(path: str, committed: list[int]) -> MemoryStore:
    store = MemoryStore(path, SYN_TEXT, SYN_VIS)
    report = store.integrity()
    assert report["ok"], report["problems"]
    trajs = {t.id: t for t in store.list_trajectories(limit=10_000)}
    assert set(committed) <= set(trajs)
    assert max(trajs) <= max(committed) + 1  # at most the one whose commit raced the kill
    for tid in trajs:
        t, nodes = store.get_trajectory(tid)
        assert len(nodes) == t.n_nodes > 0
        assert [n.step_index for n in nodes] == list(range(t.n_nodes))
        assert nodes[-1].next_id is None and all(a.next_id == b.id for a, b in zip(nodes, nodes[1:], strict=False))
    assert report["nodes"] == sum(t.n_nodes for t in trajs.values())
    return store


def test_sigkill_inside_the_transaction_leaves_only_committed_trajectories(bank):
    path = bank
    proc = _spawn("pause", path, "5")
    committed = _read_until(proc, "mid")
    assert committed == [1, 2, 3, 4, 5]
    _kill(proc)
    if not is_postgres_url(path):
        assert Path(f"{path}-wal").exists()  # the kill left the WAL behind, as a crash does
    store = _assert_intact(path, committed)
    assert [t.id for t in store.list_trajectories()] == [5, 4, 3, 2, 1]
    assert sum(s.trials for s in store.statistics()) == 5
    hits = store.retrieve("", text_embedding=np.ones(SYN_TEXT.dim), k_text=10_000, k_vis=10_000)
    assert {h.trajectory_id for h in hits} == set(committed)  # the index holds no trace of the partial one
    store.close()


@pytest.mark.parametrize("after", [3, 11])
def test_sigkill_at_an_arbitrary_point_of_a_write_loop(bank, after):
    path = bank
    proc = _spawn("loop", path)
    committed = _read_until(proc, str(after))
    _kill(proc)
    _assert_intact(path, committed).close()


def test_readers_keep_working_while_a_writer_holds_its_transaction(bank):
    path = bank
    proc = _spawn("pause", path, "3")
    try:
        committed = _read_until(proc, "mid")
        # The writer now holds the write lock with uncommitted nodes; a new reader opens and reads.
        with MemoryStore(path, SYN_TEXT, SYN_VIS) as reader:
            assert reader.counts()["trajectories"] == 3
            hits = reader.retrieve("", text_embedding=np.ones(SYN_TEXT.dim), k_text=50, k_vis=5)
            assert len(hits) == 5 and {h.trajectory_id for h in hits} <= set(committed)
            t, nodes = reader.get_trajectory(committed[0])
            assert len(nodes) == t.n_nodes
            proc.stdin.write("go\n")
            proc.stdin.flush()
            assert _read_until(proc, "committed-late") == []
            assert proc.wait(timeout=60) == 0
            reader.sync_indices()
            assert reader.counts()["trajectories"] == 4  # the writer's commit is now visible
    finally:
        if proc.poll() is None:
            _kill(proc)
        else:
            proc.stdout.close()
            proc.stdin.close()


def test_concurrent_writers_lose_no_trajectory_and_no_statistics_increment(bank):
    """Four processes add 50 trajectories each into the same two statistics cells, all at once."""
    import json

    MemoryStore(bank, SYN_TEXT, SYN_VIS).close()  # the bank exists: the writers race on rows, not on creating it
    procs = [_spawn("count", bank, "50", str(k)) for k in range(4)]
    try:
        for proc in procs:
            assert proc.stdout.readline().strip() == "ready"
        for proc in procs:
            proc.stdin.write("go\n")
            proc.stdin.flush()
        committed, tally = [], {}
        for proc in procs:
            for line in proc.stdout:  # bounded: each writer prints 50 commits and then "done"
                if line.startswith("committed "):
                    committed.append(int(line.split()[1]))
                elif line.startswith("done "):
                    for key, n in json.loads(line[5:]).items():
                        tally[key] = tally.get(key, 0) + n
                    break
            assert proc.wait(timeout=120) == 0
    finally:
        for proc in procs:
            if proc.poll() is None:
                _kill(proc)
    assert sorted(committed) == list(range(1, 201))  # every commit got its own id; none lost
    with MemoryStore(bank, SYN_TEXT, SYN_VIS) as store:
        assert store.integrity()["ok"] and store.counts()["trajectories"] == 200
        assert store.counts()["instructions"] == 1
        cells = {s.group["scene"]: s for s in store.statistics(group_by=("scene",))}
        for scene in ("scene0", "scene1"):
            assert cells[scene].successes == tally.get(f"{scene}|1", 0)
            assert cells[scene].failures == tally.get(f"{scene}|0", 0)
        assert sum(s.trials for s in cells.values()) == 200


def test_an_import_killed_between_a_commit_and_its_marker_stores_each_recording_once(tmp_path, text_encoder,
                                                                                    visual_encoder):
    """kill -9 right after a recording's rollout committed: the resumed import stores each recording
    once (30 trajectories for 30 recordings, not 31), because the content key is part of the rollout's
    own transaction rather than a second step."""
    from lab.seed import import_recordings
    from memory_store.records import save_recording
    from tests.memory_store.conftest import make_record

    rng = np.random.default_rng(7)
    folder = tmp_path / "recordings"
    for i in range(6):
        save_recording(
            folder / f"{i:03d}.npz", make_record(rng, instruction=f"task {i % 5}", n=int(rng.integers(3, 9)))
        )
    path = tmp_path / "m.sqlite"
    proc = _spawn("import", str(path), str(folder), "3")
    committed = _read_until(proc, "between")
    assert len(committed) == 3
    _kill(proc)
    with MemoryStore(path, text_encoder, visual_encoder) as store:
        assert import_recordings(store, folder) == 3  # the three not yet stored, and nothing twice
        report = store.integrity()
        assert report["ok"], report["problems"]
        assert report["trajectories"] == 6
        assert import_recordings(store, folder) == 0


def test_memory_check_reports_a_rollout_stored_twice(tmp_path):
    """Rows of an import from before content keys can hold copies; the check names them."""
    from tests.memory_store.conftest import make_record

    rec = make_record(np.random.default_rng(3), instruction="task 1", n=4)
    emb = {"task 1": np.ones(SYN_TEXT.dim)}
    with MemoryStore(tmp_path / "m.sqlite", SYN_TEXT, SYN_VIS) as store:
        first = store.add_trajectory(rec, text_embeddings=emb)
        assert store.integrity()["ok"]
        second = store.add_trajectory(rec, text_embeddings=emb)
        report = store.integrity()
        assert not report["ok"] and any(f"ids [[{first}, {second}]]" in p for p in report["problems"])
        keyed = store.add_trajectory(rec, text_embeddings=emb, key="recording:one")
        assert store.add_trajectory(rec, text_embeddings=emb, key="recording:one") == keyed
        assert store.trajectory_for_key("recording:one") == keyed and store.counts()["trajectories"] == 3
