"""Seeding the memory bank with roboharness_lh pick-and-place: layouts by seed (lh scenes have no fixed
initial states), only the item's policies, each (subtask, layout, policy) stored once."""

from __future__ import annotations

import pytest

from lab.seed import SEED_PLAN


def test_lh_seed_items_name_their_policies_and_no_fixed_states() -> None:
    lh = [i for i in SEED_PLAN if i.suite == "roboharness_lh"]
    assert lh and all(i.policies for i in lh)
    assert len({(i.task, i.obj) for i in lh}) == len(lh)


@pytest.mark.slow
@pytest.mark.sim
def test_an_lh_item_stores_expert_and_bc_pickplace_rollouts_once(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path / "home"))
    from lab.seed import run_seed_rollouts
    from memory_store.db import MemoryStore
    from memory_store.encoders import SceneCNNEncoder, shared_text_encoder

    item = next(i for i in SEED_PLAN if i.task == "lh08_tray_collect")
    with MemoryStore(tmp_path / "m.sqlite", shared_text_encoder(), SceneCNNEncoder()) as store:
        counts = run_seed_rollouts(store, plan=(item,), init_states=(0,),
                                   policies=("tamp", "bc_pickplace", "bc_articulated"), log=lambda _: None)
        trajs = store.list_trajectories()
        assert {t.policy for t in trajs} == {"privileged_expert", "bc_pickplace"}  # only the item's policies
        assert counts["stored"] == 2
        expert = next(t for t in trajs if t.policy == "privileged_expert")
        assert expert.success, "the expert's demonstration of the seeded lh subtask failed"
        again = run_seed_rollouts(store, plan=(item,), init_states=(0,), policies=("bc_pickplace",),
                                  log=lambda _: None)
        assert again["stored"] == 0 and again["already_done"] == 2
