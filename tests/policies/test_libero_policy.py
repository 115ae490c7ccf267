"""bc_libero behind the policy port, on a small seeded SceneNet written by save_scene_weights (no
simulator): the weight file's errors, both ways in, the horizon and the temporal ensemble."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from core.errors import InvalidInput, InvalidState, OutOfCompetence
from policies.learned.libero_policy import LiberoBCPolicy
from policies.learned.scene_model import SceneNet, SceneNetConfig, save_scene_weights
from policies.learned.scene_tokens import ROLE_SLICE, observation_arrays, tokens
from policies.port import Policy
from sim.subtasks import Subtask

from .fakes import cabinet_scene_obs

OPEN_TOP = Subtask("open", "wooden_cabinet_1_top_region")


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    torch.manual_seed(0)
    net = SceneNet(SceneNetConfig(d=32, heads=2, ff=64, chunk=4))
    meta = {"max_subtask_steps": 120, "tasks": 1, "episodes": 1, "seed": 0, "loss_last": 0.5}
    return save_scene_weights(net, tmp_path_factory.mktemp("w") / "bc_libero.pt", meta)


def test_a_missing_weight_file_is_a_field_level_error(tmp_path):
    with pytest.raises(InvalidInput) as err:
        LiberoBCPolicy(tmp_path / "none.pt")
    assert err.value.field == "weights" and "roboharness train bc_libero" in err.value.message


def test_acting_before_a_start_is_refused(weights):
    with pytest.raises(InvalidState):
        LiberoBCPolicy(weights).act(cabinet_scene_obs())


def test_a_whole_task_runs_for_the_callers_budget_with_bounded_actions_and_a_binary_gripper(weights):
    policy, obs = LiberoBCPolicy(weights), cabinet_scene_obs()
    policy.start_task("open the top drawer of the cabinet", obs, max_steps=6)
    actions = []
    while (a := policy.act(obs)) is not None:
        actions.append(a)
    assert len(actions) == 6
    assert all(a.shape == (7,) and np.all(np.abs(a) <= 1.0) and abs(a[6]) == 1.0 for a in actions)


def test_the_first_action_is_the_networks_first_chunk_step_and_is_reproducible(weights):
    policy, obs = LiberoBCPolicy(weights), cabinet_scene_obs()
    policy.reset(OPEN_TOP, obs)
    first = policy.act(obs)
    inp = policy._inputs
    robot, *rest = observation_arrays(obs, policy._layout)
    tok = tokens(policy._layout, robot, *rest)
    tok[:, ROLE_SLICE] = policy._roles
    with torch.no_grad():
        chunk = policy.net(torch.from_numpy(robot.astype(np.float32))[None], inp["lang"], inp["skill"],
                           torch.from_numpy(tok)[None], inp["text_ids"], inp["vocab"], inp["pad"])[0].numpy()
    assert np.allclose(first[:6], np.clip(chunk[0, :6], -1, 1), atol=1e-6)
    again = LiberoBCPolicy(weights)
    again.reset(OPEN_TOP, obs)
    assert np.array_equal(again.act(obs), first)


def test_a_grounded_subtask_flags_its_roles_and_skill_and_stops_at_the_horizon(weights):
    policy, obs = LiberoBCPolicy(weights), cabinet_scene_obs()
    assert policy.horizon == 180  # 1.5x the longest demonstrated subtask
    policy.reset(OPEN_TOP, obs)
    assert policy._roles is not None and policy._roles.any()
    assert policy._inputs["skill"].sum() == 1
    steps = 0
    while policy.act(obs) is not None:
        steps += 1
    assert steps == policy.horizon


def test_a_subtask_on_something_not_perceived_is_refused_by_check(weights):
    policy = LiberoBCPolicy(weights)
    assert isinstance(policy, Policy)
    with pytest.raises(OutOfCompetence):
        policy.check(Subtask("pick_place_on", "plate_1", "akita_black_bowl_1"), cabinet_scene_obs())
    policy.check(OPEN_TOP, cabinet_scene_obs())
    assert policy.describe()["name"] == "bc_libero" and policy.describe()["chunk"] == 4
