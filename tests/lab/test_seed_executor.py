"""Seeding on an executor: what is done is not submitted; the bank is the same whichever executor ran
the rollouts (stored in plan order)."""

from __future__ import annotations

import numpy as np
import pytest

from lab.executor import PoolExecutor
from lab.seed import SEED_PLAN, run_seed_rollouts
from memory_store.db import MemoryStore
from tests.memory_store.conftest import SYN_TEXT, SYN_VIS


class Refusing(PoolExecutor):
    """An executor that must not be given any work."""

    def __init__(self) -> None:
        super().__init__(2)

    def map(self, fn, items, *, ordered=False):
        items = list(items)
        assert items == [], f"submitted {len(items)} item(s) already done"
        return iter(())


def test_rollouts_already_in_memory_are_not_submitted(tmp_path):
    item = SEED_PLAN[0]
    with MemoryStore(tmp_path / "m.sqlite", SYN_TEXT, SYN_VIS) as store:
        for init in (0, 1):
            store.set_meta(f"seed-rollout:{item.suite}/{item.task}:{init}:privileged_expert:0", "1")
        counts = run_seed_rollouts(store, plan=(item,), init_states=(0, 1), policies=(), executor=Refusing(),
                                   log=lambda _: None)
    assert counts == {"stored": 0, "successes": 0, "out_of_competence": 0, "already_done": 2}


@pytest.mark.slow
@pytest.mark.sim
def test_a_pool_seeds_the_same_bank_as_this_process(tmp_path, text_encoder, visual_encoder):
    plan = SEED_PLAN[:2]  # libero_goal: the bowl onto the plate, the middle drawer opened (one task each)
    banks = {}
    for name, executor in (("serial", None), ("pool", PoolExecutor(2))):
        with MemoryStore(tmp_path / f"{name}.sqlite", text_encoder, visual_encoder, image_mode="none") as store:
            run_seed_rollouts(store, plan=plan, init_states=(0,), policies=(), executor=executor,
                              log=lambda _: None, image_every=1000)
            banks[name] = [(t.policy, t.success, t.n_nodes, t.context["init_state"],
                            np.stack([n.robot_state for n in store.get_trajectory(t.id)[1]]))
                           for t in store.list_trajectories()]
        if executor is not None:
            executor.close()
    assert [b[:4] for b in banks["pool"]] == [b[:4] for b in banks["serial"]]
    for a, b in zip(banks["pool"], banks["serial"], strict=True):
        np.testing.assert_allclose(a[4], b[4], atol=1e-6)
