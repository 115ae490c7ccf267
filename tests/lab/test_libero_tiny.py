"""`roboharness train bc_libero --tiny` end to end on real LIBERO: one recorded expert episode, the
training set, a checkpointed training run, a loadable weight file that acts in both of its uses."""

from __future__ import annotations

import numpy as np
import pytest

from core.paths import data_home
from core.split import LIBERO_DEV_STATES
from lab.train import libero
from lab.train.libero_demos import DemoKey, load_meta
from sim.subtasks import Subtask


def test_the_full_recipe_trains_on_dev_states_of_all_five_suites_and_holds_some_out_for_the_card():
    recipe = libero.full_recipe()
    assert set(recipe.states) < set(LIBERO_DEV_STATES)
    assert set(libero.HELD_OUT_STATES) == set(LIBERO_DEV_STATES) - set(recipe.states)
    assert {s for s, _ in recipe.tasks} == {"libero_goal", "libero_10", "libero_spatial", "libero_object",
                                           "libero_90"}
    assert len(recipe.tasks) == len(set(recipe.tasks)) == 130
    assert all(set(p.states) <= set(recipe.states) for p in recipe.parts)


@pytest.mark.sim
def test_tiny_training_records_trains_and_writes_a_policy_that_acts(goal_session, tmp_path):
    from policies.learned.libero_policy import LiberoBCPolicy

    out = tmp_path / "tiny.pt"
    assert libero.train_libero(tiny=True, seed=0, out=str(out)) == 0
    demo = DemoKey("libero_goal", 1, 0, "clean").path()
    assert demo.is_relative_to(data_home()) and load_meta(demo)["success"]
    policy = LiberoBCPolicy(out)
    assert policy.meta["tiny"] and policy.meta["episodes"] == 1
    assert policy.meta["loss_last"] < policy.meta["loss_first"]
    # a second call finds everything done: the demo file, the data cache and the finished checkpoint
    assert libero.train_libero(tiny=True, seed=0, out=str(tmp_path / "again.pt")) == 0
    again = LiberoBCPolicy(tmp_path / "again.pt")
    assert again.meta["loss_curve"] == policy.meta["loss_curve"]

    obs = goal_session.reset(seed=0, init_state=0)
    policy.start_task(goal_session.instruction, obs, max_steps=5)
    steps = 0
    while (a := policy.act(obs)) is not None:
        assert a.shape == (7,) and np.all(np.abs(a) <= 1.0)
        obs = goal_session.step(a)
        steps += 1
    assert steps == 5  # the caller's budget ends a whole task
    sub = Subtask("pick_place_on", "akita_black_bowl_1", "flat_stove_1_cook_region")
    policy.check(sub, obs)
    policy.reset(sub, obs)
    a = policy.act(obs)
    assert a is not None and np.all(np.abs(a) <= 1.0)
