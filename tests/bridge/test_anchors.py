"""The bridge's anchors from a real memory store (SQLite, MiniLM, the shipped CNN): the open-hand fallback."""

from __future__ import annotations

import numpy as np

from bridge.anchors import anchors_from_store
from bridge.targets import hand_closed
from memory_store.db import MemoryStore
from memory_store.records import NodeRecord, TrajectoryRecord

INSTR = "put the ramekin on the stove"


def _carry_bank(tmp_path, text_encoder, visual_encoder) -> tuple[MemoryStore, list[np.ndarray]]:
    """One successful rollout: hand open for steps 0-3 (reaching), shut from step 4 on (carrying);
    each frame a little darker than the last, so visual similarity follows the step."""
    rng = np.random.default_rng(7)
    base = rng.integers(0, 255, (64, 64, 3), dtype=np.uint8)
    nodes, frames = [], []
    for i in range(12):
        state = np.zeros(16)
        state[0:7] = 0.05 * i
        state[7:10] = [0.0, 0.0, 1.1 - 0.01 * i]
        state[10:14] = [1.0, 0.0, 0.0, 0.0]
        state[14:16] = [0.04, -0.04] if i < 4 else [0.002, -0.002]
        img = (base * (1.0 - 0.07 * i)).astype(np.uint8)
        frames.append(img)
        nodes.append(NodeRecord(INSTR, state, img, 0.05 * i))
    store = MemoryStore(tmp_path / "m.sqlite", text_encoder, visual_encoder)
    store.add_trajectory(TrajectoryRecord("bc_pickplace", INSTR, "pick_place_on", nodes, True))
    return store, frames


def test_an_observation_that_matches_only_the_carrying_phase_falls_back_to_open_hand_anchors(
        tmp_path, text_encoder, visual_encoder) -> None:
    store, frames = _carry_bank(tmp_path, text_encoder, visual_encoder)
    try:
        plain = anchors_from_store(store, "bc_pickplace", INSTR, frames[9], k_vis=2, l=1, fallback_factor=1)
        assert all(hand_closed(a.states[a.anchor_index])[0] for a in plain)  # the premise: every anchor carries
        got = anchors_from_store(store, "bc_pickplace", INSTR, frames[9], k_vis=2, l=1)
        assert len(got) == 2
        assert not any(hand_closed(a.states[a.anchor_index])[0] for a in got)
        # the open-hand anchors nearest the carrying phase, by the same visual ranking
        steps = sorted(int(np.argmin(np.abs(a.states[a.anchor_index][0] - 0.05 * np.arange(12)))) for a in got)
        assert steps == [2, 3]
    finally:
        store.close()


def test_a_retrieval_with_an_open_hand_state_is_left_alone(tmp_path, text_encoder, visual_encoder) -> None:
    store, frames = _carry_bank(tmp_path, text_encoder, visual_encoder)
    try:
        got = anchors_from_store(store, "bc_pickplace", INSTR, frames[3], k_vis=2, l=1)
        plain = anchors_from_store(store, "bc_pickplace", INSTR, frames[3], k_vis=2, l=1, fallback_factor=1)
        assert [a.node_id for a in got] == [a.node_id for a in plain]
        assert any(not hand_closed(a.states[a.anchor_index])[0] for a in got)
    finally:
        store.close()
