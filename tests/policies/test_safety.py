"""The safety filter: each check changes what it must, counts it, and leaves safe actions alone."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from policies.runner import run_policy
from policies.safety import (
    PANDA_JOINT_HI,
    PANDA_JOINT_LO,
    SafePolicy,
    SafetyFilter,
    SafetyLimits,
    panda_jacobian,
)
from sim.subtasks import Subtask
from sim.types import ROBOT_STATE_DIM, Observation

from .fakes import ArmAtHome, GiveUpPolicy, HoldPolicy, PushDownPolicy

HOME_Q = np.array([0.0, -0.17, 0.0, -2.44, 0.0, 2.22, 0.79])


def _state(eef=(-0.2, 0.0, 1.1), q=HOME_Q) -> np.ndarray:
    s = np.zeros(ROBOT_STATE_DIM)
    s[:7] = q
    s[7:10] = eef
    s[10:14] = (0, 0, 0, 1)
    return s


def _filter() -> SafetyFilter:
    return SafetyFilter(estop=threading.Event())


def test_safe_action_passes_unchanged_and_uncounted():
    f = _filter()
    a = np.array([0.3, -0.2, 0.1, 0.05, 0.0, -0.1, 1.0])
    assert np.array_equal(f.filter(a, _state()), a)
    assert f.report.actions == 1 and f.report.clipped == 0


def test_step_size_is_capped_per_part():
    f = _filter()
    out = f.filter(np.array([3.0, 4.0, 0, 0, 0, 2.0, -1.0]), _state())
    assert np.isclose(np.linalg.norm(out[:3]), 1.0) and np.allclose(out[:3], [0.6, 0.8, 0])
    assert np.isclose(np.linalg.norm(out[3:6]), 1.0)
    assert f.report.by_reason["max_step"] == 1


def test_workspace_box_keeps_the_next_goal_inside():
    f = _filter()
    lo = SafetyLimits().workspace_lo
    out = f.filter(np.array([0, 0, -1.0, 0, 0, 0, -1]), _state(eef=(-0.2, 0.0, lo[2] + 0.01)))
    assert np.isclose(out[2] * 0.05, -0.01)  # only down to the floor of the box
    assert f.report.by_reason["workspace"] == 1
    # Outside the box: moving back toward it is allowed, moving further out is not.
    back = f.filter(np.array([0, 0, 0.5, 0, 0, 0, -1]), _state(eef=(-0.2, 0.0, lo[2] - 0.02)))
    assert back[2] == 0.5
    out2 = f.filter(np.array([0, 0, -0.5, 0, 0, 0, -1]), _state(eef=(-0.2, 0.0, lo[2] - 0.02)))
    assert out2[2] == 0.0


def test_non_finite_action_becomes_a_hold():
    f = _filter()
    out = f.filter(np.array([np.nan, 0, 0, 0, np.inf, 0, 1.0]), _state())
    assert np.all(np.isfinite(out)) and np.allclose(out[:6], 0) and out[6] == 1.0
    assert f.report.by_reason["non_finite"] == 1


def test_emergency_stop_holds_every_action():
    stop = threading.Event()
    f = SafetyFilter(estop=stop)
    a = np.array([0.5, 0, 0, 0, 0, 0, -1.0])
    assert f.filter(a, _state())[0] == 0.5
    stop.set()
    assert f.stopped and np.allclose(f.filter(a, _state())[:6], 0)
    assert f.report.by_reason["emergency_stop"] == 1


def test_joint_guard_stops_motion_into_a_joint_limit_but_not_away_from_it():
    q = HOME_Q.copy()
    q[3] = PANDA_JOINT_HI[3] - 0.01  # elbow nearly straight: its upper limit
    J = panda_jacobian(q)
    # A Cartesian motion that mostly drives joint 4 up (toward the limit), and its opposite.
    twist = J[:, 3] / np.linalg.norm(J[:3, 3]) * 0.02
    toward = np.concatenate([twist[:3] / 0.05, twist[3:] / 0.5, [-1.0]])
    f = _filter()
    out = f.filter(toward, _state(q=q))
    assert f.report.by_reason["joint_limit"] == 1
    assert np.linalg.norm(out[:6]) < 1e-9
    away = toward.copy()
    away[:6] *= -1
    assert np.allclose(f.filter(away, _state(q=q)), away)
    assert f.report.clipped == 1
    assert np.all(PANDA_JOINT_LO < PANDA_JOINT_HI)


def test_the_safe_wrapper_clips_each_action_as_the_filter_does():
    lo = SafetyLimits().workspace_lo
    policy = SafePolicy(PushDownPolicy(), _filter())
    reference = _filter()
    for z in (lo[2] + 0.08, lo[2] + 0.01, lo[2]):  # a free step, then ever nearer the floor of the box
        obs = Observation(0, _state(eef=(-0.2, 0.0, z)), {})
        assert np.array_equal(policy.act(obs), reference.filter(PushDownPolicy().act(obs), obs.robot_state))
    assert policy.safety.report.to_dict() == reference.report.to_dict()
    assert policy.safety.report.by_reason["workspace"] == 2 and policy.name == "push_down"


def test_a_finished_policy_passes_the_safe_wrapper_uncounted():
    policy = SafePolicy(GiveUpPolicy(), _filter())
    assert policy.act(Observation(0, _state(), {})) is None and policy.safety.report.actions == 0


def test_the_safe_wrapper_holds_the_arm_under_the_emergency_stop():
    stop = threading.Event()
    policy = SafePolicy(PushDownPolicy(), SafetyFilter(estop=stop))
    stop.set()
    out = policy.act(Observation(0, _state(), {}))
    assert out is not None and np.allclose(out[:6], 0) and out[6] == -1.0


def test_a_malformed_action_is_reported_as_the_policys_error():
    class FiveFloats(HoldPolicy):
        def act(self, obs):
            return np.zeros(5)

    cube = Subtask("pick_place_on", "cube_1", "plate_1")
    rollout = run_policy(ArmAtHome(), FiveFloats(), cube, max_steps=10)
    assert (rollout.failure_reason, rollout.steps) == ("policy_error", 0)
    assert "ValueError" in rollout.message and "7 components" in rollout.message


@pytest.mark.sim
def test_analytic_jacobian_matches_mujoco(fresh):
    import mujoco

    gt = fresh.ground_truth()
    m, d = gt["model"], gt["data"]
    q = fresh.observe().robot_state[:7]
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, jr, m.site("gripper0_grip_site").id)
    idx = [m.joint(f"robot0_joint{i}").dofadr[0] for i in range(1, 8)]
    J = panda_jacobian(q)
    assert np.abs(J[3:] - jr[:, idx]).max() < 1e-3
    assert np.abs(J[:3] - jp[:, idx]).max() < 0.005


@pytest.mark.sim
def test_filter_keeps_the_hand_off_the_table_in_the_simulator(fresh):
    lo = SafetyLimits().workspace_lo[2]
    rollout = run_policy(fresh, PushDownPolicy(), Subtask("turn_on", "flat_stove_1"), max_steps=40, record=False)
    assert rollout.failure_reason == "timeout"
    assert rollout.clipped_actions > 0 and rollout.safety["by_reason"]["workspace"] > 0
    assert rollout.terminal_robot_state[9] > lo - 0.01
