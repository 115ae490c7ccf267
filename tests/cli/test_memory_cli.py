"""`roboharness memory check|stats|seed` through the real CLI entry point."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from cli.main import main
from memory_store.db import MemoryStore
from tests.memory_store.conftest import make_record


@pytest.fixture()
def db(tmp_path, text_encoder, visual_encoder):
    path = tmp_path / "memory.sqlite"
    rng = np.random.default_rng(0)
    with MemoryStore(path, text_encoder, visual_encoder) as store:
        for success in (True, False, True):
            store.add_trajectory(make_record(rng, n=3, success=success))
    return path


def test_check_verifies_and_stats_prints_the_posterior(db, capsys):
    assert main(["memory", "check", "--db", str(db)]) == 0
    out = capsys.readouterr().out
    assert "3 trajectories" in out and "9 nodes" in out and out.strip().endswith("ok")
    assert main(["memory", "stats", "--db", str(db)]) == 0
    out = capsys.readouterr().out
    assert "| tamp | pick_place | none | 2 | 1 | 0.6" in out


def test_check_rebuilds_a_missing_index(db, capsys):
    (db.parent / "memory.sqlite.text.faiss").unlink()
    assert main(["memory", "check", "--db", str(db)]) == 0
    assert "faiss index rebuilt (1 entries)" in capsys.readouterr().out


def test_foreign_database_is_refused_with_exit_code_2(tmp_path, capsys):
    path = tmp_path / "other.sqlite"
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE t(x)")
    conn.commit()
    conn.close()
    assert main(["memory", "check", "--db", str(path)]) == 2
    assert "[store_corrupt]" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.sim
def test_quick_seed_records_real_libero_rollouts_once(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path / "home"))
    db = tmp_path / "seeded.sqlite"
    assert main(["memory", "seed", "--quick", "--db", str(db)]) == 0
    from memory_store.encoders import SceneCNNEncoder, shared_text_encoder

    with MemoryStore(db, shared_text_encoder(), SceneCNNEncoder()) as store:
        trajs = store.list_trajectories()
        assert {t.policy for t in trajs} >= {"privileged_expert", "tamp"}
        successful = {t.policy for t in trajs if t.success}
        assert successful, "no seed rollout succeeded"
        # The query observation: the first frame of another policy's rollout of the same subtask.
        policy = "tamp" if "tamp" in successful else sorted(successful)[0]
        other = [t for t in trajs if t.policy != policy][0]
        _, other_nodes = store.get_trajectory(other.id)
        frame = store.get_image(other_nodes[0].id)
        hits = store.retrieve("place the bowl onto the plate", frame, k_vis=5, policy=policy, success_only=True)
        assert hits and all(h.instruction == "put the bowl on the plate" and h.policy == policy and h.success
                            for h in hits)
        # The visually closest step of that policy's rollout is near its start, as the query frame is.
        first = store.get_node(hits[0].node_id).node
        assert first.step_index <= 20, first.step_index
    assert main(["memory", "seed", "--quick", "--db", str(db)]) == 0
    out = capsys.readouterr().out
    assert "stored 0 new rollouts" in out and "already in memory" in out


def test_copy_moves_a_seeded_file_into_a_postgresql_bank_the_other_commands_then_read(db, pg_cluster, capsys):
    url = pg_cluster.new_bank_url()
    assert main(["memory", "copy", "--db", str(db), "--to", url]) == 0
    assert "copied 3 trajectories" in capsys.readouterr().out
    assert main(["memory", "copy", "--db", str(db), "--to", url]) == 0
    assert "nothing copied" in capsys.readouterr().out
    assert main(["memory", "check", "--db", url]) == 0
    out = capsys.readouterr().out
    assert "3 trajectories" in out and "faiss index rebuilt" in out and out.strip().endswith("ok")
    assert main(["memory", "stats", "--db", url]) == 0
    assert "| tamp | pick_place | none | 2 | 1 | 0.6" in capsys.readouterr().out
