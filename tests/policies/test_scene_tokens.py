"""bc_libero's input adapter: scene tokens from an Observation, roles from a grounded subtask."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from core.errors import OutOfCompetence
from policies.learned.scene_model import SceneNet, SceneNetConfig
from policies.learned.scene_tokens import (
    ROLE_SLICE,
    TOKEN_DIM,
    body_text,
    joint_text,
    observation_arrays,
    observation_layout,
    subtask_roles,
    tokens,
)
from sim.subtasks import Subtask

from .fakes import cabinet_scene_obs


def test_token_texts_drop_the_instance_number():
    assert body_text("akita_black_bowl_2") == "akita black bowl"
    assert joint_text("wooden_cabinet_1_top_level") == "wooden cabinet top level"


def test_tokens_hold_relative_positions_the_joint_value_and_its_fixtures_pose():
    obs = cabinet_scene_obs()
    layout = observation_layout(obs)
    assert layout.bodies == ("akita_black_bowl_1", "akita_black_bowl_2", "wooden_cabinet_1")
    tok = tokens(layout, *observation_arrays(obs, layout))
    assert tok.shape == (5, TOKEN_DIM)
    assert np.allclose(tok[0, 2:5], [0.1, -0.2, -0.1])  # bowl 1 minus the grip site
    assert np.allclose(tok[0, 17:23], [-0.05, -0.05, 0, 0.05, 0.05, 0.04])
    top = 3 + layout.joints.index("wooden_cabinet_1_top_level")
    assert tok[top, 1] == 1 and tok[top, 23] == pytest.approx(-0.1)
    assert np.allclose(tok[top, 5:8], [0.0, 0.3, 0.9])
    # the grip site in the cabinet's frame: 0.3 m along its -x once turned a quarter
    assert np.allclose(tok[2, 8:11], [-0.3, 0.0, 0.1], atol=1e-6)


def test_roles_flag_the_object_its_part_joint_and_the_target():
    layout = observation_layout(cabinet_scene_obs())
    roles = subtask_roles(layout, Subtask("open", "wooden_cabinet_1_top_region"))
    top = 3 + layout.joints.index("wooden_cabinet_1_top_level")
    assert set(np.nonzero(roles[:, 0])[0]) == {2, top} and not roles[:, 1].any()
    roles = subtask_roles(layout, Subtask("pick_place_in", "akita_black_bowl_2", "wooden_cabinet_1_top_region"))
    assert np.nonzero(roles[:, 0])[0].tolist() == [1]
    assert set(np.nonzero(roles[:, 1])[0]) == {2, top}


def test_an_unperceived_object_or_part_is_refused_before_acting():
    layout = observation_layout(cabinet_scene_obs())
    with pytest.raises(OutOfCompetence):
        subtask_roles(layout, Subtask("pick_place_on", "plate_1", "akita_black_bowl_1"))
    with pytest.raises(OutOfCompetence):
        subtask_roles(layout, Subtask("turn_on", "flat_stove_1"))


def test_the_network_does_not_depend_on_token_order():
    torch.manual_seed(0)
    net = SceneNet(SceneNetConfig(d=32, heads=2, ff=64)).eval()
    obs = cabinet_scene_obs()
    layout = observation_layout(obs)
    robot, *rest = observation_arrays(obs, layout)
    tok = tokens(layout, robot, *rest)
    tok[:, ROLE_SLICE] = 0
    args = (torch.from_numpy(robot).float()[None], torch.randn(1, 384), torch.zeros(1, 6))
    vocab = torch.randn(layout.n, 384)
    perm = torch.tensor([4, 2, 0, 3, 1])
    with torch.no_grad():
        a = net(
            *args, torch.from_numpy(tok)[None], torch.arange(layout.n)[None], vocab, torch.zeros(1, 5, dtype=torch.bool)
        )
        b = net(*args, torch.from_numpy(tok)[None, perm], perm[None], vocab, torch.zeros(1, 5, dtype=torch.bool))
    assert torch.allclose(a, b, atol=1e-5)
