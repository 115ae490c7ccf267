"""Hierarchical retrieval on both backends: agreement with exhaustive search, filters, the faiss index
(persisted beside a SQLite file, rebuilt from the table of a PostgreSQL bank)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from memory_store.db import MemoryStore
from memory_store.encoders import normalize_rows
from memory_store.records import NodeRecord, TrajectoryRecord
from memory_store.retrieval import exact_retrieve
from tests.memory_store.conftest import SYN_TEXT, SYN_VIS, make_record


def _synthetic_store(path, rng, n_instr=12, trajs_per=3, nodes_per=15):
    """Clustered instruction embeddings; per-trajectory visual embeddings drifting along the rollout."""
    centres = normalize_rows(rng.normal(size=(3, SYN_TEXT.dim)))
    text = {f"instruction {i}": normalize_rows(centres[i % 3] + 0.4 * rng.normal(size=SYN_TEXT.dim))
            for i in range(n_instr)}
    store = MemoryStore(path, SYN_TEXT, SYN_VIS)
    vis_all, instr_all = [], []
    names = list(text)
    for i, name in enumerate(names):
        for j in range(trajs_per):
            start = rng.normal(size=SYN_VIS.dim)
            vis = normalize_rows(start + np.cumsum(0.3 * rng.normal(size=(nodes_per, SYN_VIS.dim)), axis=0))
            rec = make_record(rng, policy=("tamp", "bc")[j % 2], instruction=name, n=nodes_per, success=j != 2)
            store.add_trajectory(rec, text_embeddings={name: text[name]}, visual_embeddings=vis)
            vis_all.append(vis)
            instr_all += [i] * nodes_per
    return store, np.stack([text[n] for n in names]), np.asarray(instr_all), np.concatenate(vis_all)


def test_hierarchical_retrieval_equals_exhaustive_node_level_search(bank):
    rng = np.random.default_rng(0)
    store, text_emb, node_instr, vis = _synthetic_store(bank, rng)
    for q in range(20):
        q_text = normalize_rows(text_emb[q % len(text_emb)] + 0.3 * rng.normal(size=SYN_TEXT.dim))
        q_vis = normalize_rows(vis[rng.integers(len(vis))] + 0.2 * rng.normal(size=SYN_VIS.dim))
        for k_text in (10, 45, 100):
            hits = store.retrieve("", text_embedding=q_text, visual_embedding=q_vis, k_text=k_text, k_vis=8)
            want = exact_retrieve(text_emb, node_instr, vis, q_text, q_vis, k_text, 8) + 1  # node ids from 1
            assert [h.node_id for h in hits] == list(want)
            assert all(hits[i].visual_score >= hits[i + 1].visual_score for i in range(len(hits) - 1))
    store.close()


def test_filters_restrict_to_one_policy_and_successful_trajectories(bank):
    rng = np.random.default_rng(1)
    store, text_emb, _, vis = _synthetic_store(bank, rng)
    hits = store.retrieve("", text_embedding=text_emb[0], visual_embedding=vis[0], k_text=40, k_vis=40,
                          policy="tamp", success_only=True)
    assert len(hits) == 40
    assert {h.policy for h in hits} == {"tamp"} and all(h.success for h in hits)
    for h in hits:
        traj, _ = store.get_trajectory(h.trajectory_id)
        assert traj.policy == "tamp" and traj.success
    assert store.retrieve("", text_embedding=text_emb[0], policy="nobody") == []
    store.close()


def test_index_persists_and_catches_up_after_a_crash_between_commit_and_save(tmp_path):
    rng = np.random.default_rng(2)
    path = tmp_path / "m.sqlite"
    store, text_emb, _, _ = _synthetic_store(path, rng, n_instr=4)
    store.close()
    sidecar = json.loads((tmp_path / "m.sqlite.text.json").read_text())
    assert sidecar["hwm"] == 4 and sidecar["count"] == 4
    saved_index = (tmp_path / "m.sqlite.text.faiss").read_bytes()
    saved_sidecar = (tmp_path / "m.sqlite.text.json").read_text()
    store = MemoryStore(path, SYN_TEXT, SYN_VIS)
    assert not store.text_index.rebuilt
    rec = make_record(rng, instruction="a brand new instruction", n=3)
    new_vec = normalize_rows(rng.normal(size=SYN_TEXT.dim))
    store.add_trajectory(rec, text_embeddings={rec.instruction: new_vec}, visual_embeddings=rng.normal(size=(3, 16)))
    store.close()
    # Simulate the crash: the database committed, the index files are from before.
    (tmp_path / "m.sqlite.text.faiss").write_bytes(saved_index)
    (tmp_path / "m.sqlite.text.json").write_text(saved_sidecar)
    with MemoryStore(path, SYN_TEXT, SYN_VIS) as again:
        assert not again.text_index.rebuilt  # loaded and caught up, not rebuilt
        assert len(again.text_index) == 5
        [hit] = again.retrieve("", text_embedding=new_vec, k_vis=1)
        assert hit.instruction == "a brand new instruction" and hit.text_score == pytest.approx(1.0, abs=1e-5)
    assert json.loads((tmp_path / "m.sqlite.text.json").read_text())["hwm"] == 5


@pytest.mark.parametrize("damage", ["garbage_index", "index_ahead_of_db", "wrong_encoder"])
def test_inconsistent_index_files_are_rebuilt_from_the_database(tmp_path, damage):
    rng = np.random.default_rng(3)
    path = tmp_path / "m.sqlite"
    store, text_emb, _, _ = _synthetic_store(path, rng, n_instr=4, trajs_per=1)
    store.close()
    side = tmp_path / "m.sqlite.text.json"
    meta = json.loads(side.read_text())
    if damage == "garbage_index":
        (tmp_path / "m.sqlite.text.faiss").write_bytes(b"\x00" * 100)
    elif damage == "index_ahead_of_db":
        side.write_text(json.dumps({**meta, "hwm": 99}))
    else:
        side.write_text(json.dumps({**meta, "encoder": "someone-else@0"}))
    with MemoryStore(path, SYN_TEXT, SYN_VIS) as again:
        assert again.text_index.rebuilt and len(again.text_index) == 4
        hits = again.retrieve("", text_embedding=text_emb[2], k_vis=1)
        assert hits[0].instruction == "instruction 2"


def test_real_minilm_finds_the_paraphrased_subtask_and_the_visually_closest_step(bank, text_encoder,
                                                                                   visual_encoder):
    rng = np.random.default_rng(4)
    with MemoryStore(bank, text_encoder, visual_encoder) as store:
        frames = {}
        for instr in ("put the black bowl on the plate", "open the top drawer of the cabinet",
                      "turn on the stove"):
            base = rng.integers(0, 255, (64, 64, 3), dtype=np.uint8)
            nodes = []
            for i in range(10):  # a frame that darkens step by step: distinct but related images
                img = (base * (1.0 - 0.08 * i)).astype(np.uint8)
                nodes.append(NodeRecord(instr, rng.normal(size=16), img, 0.05 * i))
            frames[instr] = [n.image for n in nodes]
            store.add_trajectory(TrajectoryRecord("tamp", instr, "skill", nodes, True))
        hits = store.retrieve("place the black bowl onto the plate", frames["put the black bowl on the plate"][6],
                              k_text=10, k_vis=3)
        assert {h.instruction for h in hits} == {"put the black bowl on the plate"}
        _, nodes = store.get_trajectory(hits[0].trajectory_id)
        assert hits[0].node_id == nodes[6].id


def test_bridge_trajectories_can_be_left_out_and_weak_matches_dropped(bank):
    rng = np.random.default_rng(5)
    with MemoryStore(bank, SYN_TEXT, SYN_VIS) as store:
        a, b = normalize_rows(rng.normal(size=(2, SYN_TEXT.dim)))
        plain = make_record(rng, instruction="reach the bowl", n=4)
        bridge = make_record(rng, instruction="reach the bowl", n=4)
        bridge.is_bridge = True
        other = make_record(rng, instruction="something unrelated", n=4)
        for rec, emb in ((plain, a), (bridge, a), (other, b)):
            store.add_trajectory(rec, text_embeddings={rec.instruction: emb},
                                 visual_embeddings=rng.normal(size=(4, SYN_VIS.dim)))
        hits = store.retrieve("", text_embedding=a, k_text=100, k_vis=100, include_bridges=False)
        assert {h.trajectory_id for h in hits} == {1, 3}
        hits = store.retrieve("", text_embedding=a, k_text=100, k_vis=100, min_text_score=0.9)
        assert {h.trajectory_id for h in hits} == {1, 2}


def test_a_postgresql_bank_rebuilds_its_index_from_the_table_and_catches_up_with_other_writers(pg_cluster):
    rng = np.random.default_rng(6)
    url = pg_cluster.new_bank_url()
    store, text_emb, _, _ = _synthetic_store(url, rng, n_instr=4, trajs_per=1)
    with MemoryStore(url, SYN_TEXT, SYN_VIS) as other:  # a second machine's process, say
        assert other.text_index.rebuilt and len(other.text_index) == 4
        rec = make_record(rng, instruction="a brand new instruction", n=3)
        new_vec = normalize_rows(rng.normal(size=SYN_TEXT.dim))
        other.add_trajectory(rec, text_embeddings={rec.instruction: new_vec},
                             visual_embeddings=rng.normal(size=(3, SYN_VIS.dim)))
    [hit] = store.retrieve("", text_embedding=new_vec, k_vis=1)  # the first process sees it on its next query
    assert hit.instruction == "a brand new instruction" and hit.text_score == pytest.approx(1.0, abs=1e-5)
    assert len(store.text_index) == 5 and store.node_cache.hwm == store.counts()["nodes"]
    store.close()
