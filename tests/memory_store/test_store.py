"""MemoryStore on real SQLite and on a real PostgreSQL server, with the real MiniLM and the shipped CNN."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput, StoreError
from memory_store.db import MemoryStore, UnknownNode
from memory_store.encoders import PrecomputedEncoder
from memory_store.records import NodeRecord, TrajectoryRecord
from tests.memory_store.conftest import make_record


@pytest.fixture()
def store(bank, text_encoder, visual_encoder):
    with MemoryStore(bank, text_encoder, visual_encoder) as s:
        yield s


def test_trajectory_nodes_are_linked_in_order_with_state_and_image(store):
    rng = np.random.default_rng(1)
    rec = make_record(rng, n=6, image=True)
    tid = store.add_trajectory(rec)
    traj, nodes = store.get_trajectory(tid)
    assert traj.n_nodes == 6 and traj.policy == "tamp" and traj.success
    assert [n.step_index for n in nodes] == list(range(6))
    assert nodes[0].prev_id is None and nodes[-1].next_id is None
    for a, b in zip(nodes, nodes[1:], strict=False):
        assert a.next_id == b.id and b.prev_id == a.id
    np.testing.assert_allclose(nodes[3].robot_state, rec.nodes[3].robot_state, rtol=1e-6)
    assert nodes[3].extra == {"i": 3}
    np.testing.assert_array_equal(store.get_image(nodes[2].id), rec.nodes[2].image)


def test_get_node_window_returns_temporal_neighbours_clipped_to_trajectory(store):
    rng = np.random.default_rng(2)
    store.add_trajectory(make_record(rng, n=5))
    tid = store.add_trajectory(make_record(rng, n=8))
    _, nodes = store.get_trajectory(tid)
    win = store.get_node(nodes[1].id, window=3)
    assert win.node.id == nodes[1].id
    assert [n.step_index for n in win.neighbours] == [0, 1, 2, 3, 4]
    assert all(n.trajectory_id == tid for n in win.neighbours)
    with pytest.raises(UnknownNode):
        store.get_node(10_000)


def test_statistics_update_with_each_trajectory_and_give_beta_posterior(store):
    rng = np.random.default_rng(3)
    for success in (True, True, True, False):
        store.add_trajectory(make_record(rng, policy="bc", n=3, success=success,
                                         scene="kitchen", perturbation="lighting"))
    store.add_trajectory(make_record(rng, policy="bc", n=3, success=False, scene="kitchen"))
    [overall] = store.statistics(policy="bc")
    assert (overall.successes, overall.failures, overall.trials) == (3, 2, 5)
    assert overall.posterior_mean == pytest.approx(4 / 7)
    assert 0.0 < overall.ci95_low < overall.posterior_mean < overall.ci95_high < 1.0
    by_pert = {s.group["perturbation"]: s for s in store.statistics(policy="bc", group_by=("perturbation",))}
    assert (by_pert["lighting"].successes, by_pert["lighting"].failures) == (3, 1)
    assert (by_pert["none"].successes, by_pert["none"].failures) == (0, 1)
    assert overall.mean_duration_s == pytest.approx(0.15)


def test_invalid_record_writes_nothing(store):
    rng = np.random.default_rng(4)
    bad = make_record(rng, n=4)
    bad.nodes[2].robot_state = np.zeros(7)
    with pytest.raises(InvalidInput, match=r"nodes\[2\].robot_state"):
        store.add_trajectory(bad)
    assert store.counts()["trajectories"] == 0 and store.counts()["nodes"] == 0


def test_failure_inside_the_transaction_rolls_everything_back(store, monkeypatch):
    rng = np.random.default_rng(5)
    store.add_trajectory(make_record(rng, n=3))
    import memory_store.stats as stats_mod

    def broken(*args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(stats_mod, "record", broken)  # fails after the nodes were inserted
    with pytest.raises(RuntimeError):
        store.add_trajectory(make_record(rng, instruction="open the top drawer", n=4))
    counts = store.counts()
    assert counts == {"trajectories": 1, "nodes": 3, "instructions": 1, "policies": 1}
    assert store.integrity()["ok"]


def test_mixing_encoder_versions_is_refused_unless_reembedding(bank, text_encoder, visual_encoder):
    path = bank
    rng = np.random.default_rng(6)
    with MemoryStore(path, text_encoder, visual_encoder) as s:
        s.add_trajectory(make_record(rng, n=3, image=True))
    other = PrecomputedEncoder("visual", visual_encoder.name, "other-version", visual_encoder.dim)
    with pytest.raises(StoreError, match="Mixing encoder versions is refused"):
        MemoryStore(path, text_encoder, other)

    class Negated:
        """A different visual encoder version that really encodes (the CNN, negated)."""
        kind, name, version, dim = "visual", "negated-cnn", "1", visual_encoder.dim

        def encode(self, items):
            return -visual_encoder.encode(items)

    with MemoryStore(path, text_encoder, Negated(), reembed=True) as s:
        _, nodes = s.get_trajectory(1)
        img = s.get_image(nodes[0].id)
        [hit] = s.retrieve("put the bowl on the plate", img, k_vis=1)
        assert hit.visual_score == pytest.approx(1.0, abs=1e-5)
        assert s.integrity()["ok"]


def test_images_can_live_in_files_beside_the_database(tmp_path, text_encoder, visual_encoder):
    rng = np.random.default_rng(7)
    with MemoryStore(tmp_path / "m.sqlite", text_encoder, visual_encoder, image_mode="file") as s:
        rec = make_record(rng, n=2, image=True)
        tid = s.add_trajectory(rec)
        _, nodes = s.get_trajectory(tid)
        np.testing.assert_array_equal(s.get_image(nodes[1].id), rec.nodes[1].image)
    assert len(list((tmp_path / "m.sqlite.images").rglob("*.png"))) == 2


def test_a_postgresql_bank_refuses_image_files_it_could_not_share(pg_cluster, text_encoder, visual_encoder):
    with pytest.raises(InvalidInput, match="image_mode='file'") as info:
        MemoryStore(pg_cluster.new_bank_url(), text_encoder, visual_encoder, image_mode="file")
    assert info.value.field == "image_mode"


def test_policy_bank_is_a_view_restricted_to_one_policy(store):
    rng = np.random.default_rng(8)
    store.add_trajectory(make_record(rng, policy="tamp", n=3))
    store.add_trajectory(make_record(rng, policy="bc", n=3))
    bank = store.bank("bc")
    assert [t.policy for t in bank.trajectories()] == ["bc"]
    assert {h.policy for h in bank.retrieve("put the bowl on the plate", k_vis=10)} == {"bc"}
    assert store.policies() == ["bc", "tamp"]


def test_node_without_image_has_no_visual_embedding_and_ranks_after_imaged_ones(store):
    rng = np.random.default_rng(9)
    rec = make_record(rng, n=4, image=True)
    rec.nodes[1] = NodeRecord(rec.instruction, rng.normal(size=16), None, 0.05)
    store.add_trajectory(rec)
    hits = store.retrieve(rec.instruction, rec.nodes[0].image, k_vis=4)
    assert hits[-1].visual_score is None and all(h.visual_score is not None for h in hits[:-1])
    assert hits[0].visual_score == pytest.approx(1.0, abs=1e-5)


def test_trajectory_record_requires_nodes():
    rec = TrajectoryRecord("tamp", "g", "pick", [], True)
    with pytest.raises(InvalidInput, match="at least one node"):
        rec.validate()


def test_empty_store_retrieves_nothing_and_has_no_statistics(store):
    assert store.retrieve("put the bowl on the plate") == []
    assert store.statistics() == []
    assert store.integrity()["ok"]
