"""The learned policies' input adapter and instruction wording: pure functions, no simulator."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import OutOfCompetence
from policies.learned.features import STATE_DIM, ground, quat_to_mat, resolve_joint, state_features
from policies.learned.instructions import instruction_of, instructions_for
from sim.subtasks import Subtask
from sim.types import ObjectPose, Observation


def _obs(eef: tuple[float, float, float] = (0.0, 0.0, 1.0), cabinet_yaw: float = 0.0) -> Observation:
    rs = np.zeros(16)
    rs[7:10] = eef
    rs[10:14] = [0, 0, 0, 1]
    half = cabinet_yaw / 2
    cab = ObjectPose("wooden_cabinet_1", np.array([0.1, 0.2, 0.9]), np.array([0, 0, np.sin(half), np.cos(half)]))
    plate = ObjectPose("plate_1", np.array([0.0, -0.1, 0.9]), np.array([0, 0, 0, 1.0]))
    return Observation(step=0, robot_state=rs, perception={"wooden_cabinet_1": cab, "plate_1": plate},
                       articulation={"wooden_cabinet_1_top_level": -0.1, "wooden_cabinet_1_middle_level": 0.0})


def test_quaternion_to_matrix_rotates_about_z() -> None:
    r = quat_to_mat(np.array([0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)]))
    assert np.allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-9)


def test_drawer_part_grounds_to_cabinet_pose_and_its_own_level_joint() -> None:
    g = ground(Subtask("open", "wooden_cabinet_1_top_region"), _obs(), needs_joint=True)
    assert (g.anchor, g.joint) == ("wooden_cabinet_1", "wooden_cabinet_1_top_level")
    assert resolve_joint("wooden_cabinet_1_middle_region", _obs().articulation) == "wooden_cabinet_1_middle_level"


def test_features_are_relative_to_the_anchor_frame() -> None:
    # The same end effector offset in the cabinet's frame gives the same local features, whatever its yaw.
    g = ground(Subtask("open", "wooden_cabinet_1_top_region"), _obs(), needs_joint=True)
    a = state_features(_obs(eef=(0.1 + 0.3, 0.2, 1.0), cabinet_yaw=0.0), g)
    b = state_features(_obs(eef=(0.1, 0.2 + 0.3, 1.0), cabinet_yaw=np.pi / 2), g)
    assert a.shape == (STATE_DIM,)
    assert np.allclose(a[19:22], b[19:22], atol=1e-6)  # position in the anchor frame
    assert not np.allclose(a[16:19], b[16:19])  # world-frame offset differs
    assert a[-2] == pytest.approx(-0.1) and a[-1] == 1.0


def test_unperceived_object_is_out_of_competence_before_acting() -> None:
    with pytest.raises(OutOfCompetence, match="microwave_1"):
        ground(Subtask("open", "microwave_1"), _obs(), needs_joint=True)
    with pytest.raises(OutOfCompetence, match="target"):
        ground(Subtask("pick_place_on", "plate_1", "basket_1"), _obs(), needs_joint=False)


def test_instruction_wordings_name_the_part_and_skill() -> None:
    st = Subtask("close", "wooden_cabinet_1_bottom_region")
    words = instructions_for(st)
    assert words[0] == "close the bottom drawer of the cabinet" and len(words) == 3
    assert instruction_of(Subtask("turn_on", "flat_stove_1")) == "turn on the stove"
    assert instruction_of(Subtask("turn_on", "flat_stove_1", instruction="heat it")) == "heat it"
    assert instructions_for(Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"))[0] == \
        "put the black bowl on the plate"
