"""Panda kinematics for the bridge's candidates: calibrated on memory, consistent candidates."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bridge.kinematics import PandaKinematics, flange_frames
from bridge.targets import AnchorWindow, BridgeConfig, build_distribution, sample_candidates

HOME_Q = np.array([0.0, -0.161, 0.0, -2.445, 0.0, 2.227, 0.785])
TRUE = PandaKinematics(base=np.array([-0.66, 0.0, 0.912]), tool_pos=np.array([0.0, 0.0, 0.097]),
                       tool_rot=Rotation.from_euler("z", -135, degrees=True).as_matrix(),
                       pos_residual=0.0, rot_residual=0.0)


def _states(rng: np.random.Generator, n: int, model: PandaKinematics = TRUE) -> np.ndarray:
    q = HOME_Q + rng.normal(0, 0.3, size=(n, 7))
    s = np.zeros((n, 16))
    s[:, :7] = q
    s[:, 14], s[:, 15] = 0.039, -0.039
    return model.complete(s)


def test_flange_at_zero_joints_is_the_datasheet_stack() -> None:
    rot, pos = flange_frames(np.zeros((1, 7)))
    # all links stacked: 0.333 + 0.316 + 0.384 up, minus the flange 0.107 pointing down; 0.088 forward
    np.testing.assert_allclose(pos[0], [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107], atol=1e-9)
    np.testing.assert_allclose(rot[0] @ np.array([0, 0, 1.0]), [0, 0, -1.0], atol=1e-9)


def test_calibration_recovers_base_and_tool_from_memory_states() -> None:
    states = _states(np.random.default_rng(0), 60)
    fitted = PandaKinematics.fit(states)
    assert fitted.ok and fitted.pos_residual < 1e-6 and fitted.rot_residual < 1e-5
    np.testing.assert_allclose(fitted.base, TRUE.base, atol=1e-6)
    np.testing.assert_allclose(fitted.tool_pos, TRUE.tool_pos, atol=1e-6)
    np.testing.assert_allclose(fitted.tool_rot, TRUE.tool_rot, atol=1e-6)


def test_states_of_no_panda_are_not_trusted() -> None:
    states = np.random.default_rng(1).normal(size=(60, 16))
    assert not PandaKinematics.fit(states).ok
    anchors = [AnchorWindow("a", "t", states[:20], 10), AnchorWindow("b", "u", states[20:40], 10)]
    assert build_distribution(anchors, BridgeConfig()).kinematics is None


def _trajectory_anchors(rng: np.random.Generator) -> list[AnchorWindow]:
    out = []
    for i in range(4):
        q0 = HOME_Q + rng.normal(0, 0.05, 7)
        q = q0 + np.linspace(0, 1, 21)[:, None] * np.array([0.3, 0.2, 0.0, 0.3, 0.0, -0.2, 0.4])
        s = np.zeros((21, 16))
        s[:, :7], s[:, 14], s[:, 15] = q, 0.039, -0.039
        out.append(AnchorWindow(f"n{i}", f"t{i}", TRUE.complete(s), 10))
    return out


def test_sampled_candidates_are_states_a_panda_can_be_in() -> None:
    rng = np.random.default_rng(2)
    dist = build_distribution(_trajectory_anchors(rng), BridgeConfig())
    assert dist.kinematics is not None
    cands = sample_candidates(dist, 256, 0.5, np.random.default_rng(3))
    recomputed = dist.kinematics.complete(cands, dist.quat_ref)
    np.testing.assert_allclose(recomputed, cands, atol=1e-6)  # pose = FK(joints) for every candidate
    assert np.abs(cands[len(dist.states):, :7] - dist.states[0, :7]).max() > 0.01  # the joints were explored


def test_without_kinematics_candidates_perturb_every_component() -> None:
    rng = np.random.default_rng(2)
    dist = build_distribution(_trajectory_anchors(rng), BridgeConfig(kinematic_candidates=False))
    assert dist.kinematics is None
    cands = sample_candidates(dist, 256, 0.5, np.random.default_rng(3))
    gap = np.abs(TRUE.complete(cands) - cands)[:, 7:10].max()
    assert gap > 0.005  # the pose no longer follows from the joints: what the kinematic sampling fixes


@pytest.mark.parametrize("seed", [0, 1])
def test_quaternion_follows_the_distributions_hemisphere(seed: int) -> None:
    states = _states(np.random.default_rng(seed), 10)
    ref = -states[0, 10:14]
    out = TRUE.complete(states, ref)
    assert np.all(out[:, 10:14] @ ref >= 0)


def test_candidates_keep_a_memory_states_hand_opening() -> None:
    rng = np.random.default_rng(4)
    for kinematic in (True, False):
        dist = build_distribution(_trajectory_anchors(rng), BridgeConfig(kinematic_candidates=kinematic))
        cands = sample_candidates(dist, 256, 1.0, np.random.default_rng(5))
        memory_hands = {tuple(np.round(s[14:16], 9)) for s in dist.states}
        assert {tuple(np.round(c[14:16], 9)) for c in cands} <= memory_hands  # never a hand memory has not had
