"""Bridge execution in a real LIBERO session: the grip site AND the arm's posture reach s*."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def session():
    from sim.session import create_session
    from sim.suites import get_task

    s = create_session(get_task("roboharness_lh", "lh07_stove_bowl_wine"), seed=5)
    yield s
    s.close()


def _drift_posture(session, q_offset: np.ndarray, steps: int = 40) -> None:
    """What another policy leaves behind: the same hand pose, the elbow swung in the null space."""
    from bridge.execution import _posture_controller

    ctrl = _posture_controller(session)
    saved = np.array(ctrl.initial_joint, copy=True)
    ctrl.initial_joint = saved + q_offset
    for _ in range(steps):
        session.step(np.array([0, 0, 0, 0, 0, 0, -1.0]))
    ctrl.initial_joint = saved


def test_posture_control_brings_the_joints_to_the_target_not_only_the_hand(session) -> None:
    from bridge.execution import _posture_controller, execute_plan
    from bridge.targets import AnchorWindow, BridgeConfig, build_bridge
    from lab.handoff.snapshot import SessionSnapshot

    session.reset(seed=5)
    states = [session.step(np.array([0.15, 0.0, -0.1, 0, 0, 0, -1.0])).robot_state for _ in range(13)]
    anchors = [AnchorWindow("n0", "t0", np.stack(states), 6)]  # the next policy's region: this short motion
    _drift_posture(session, np.array([0.0, 0.0, 0.5, 0.0, -0.5, 0.0, 0.0]))
    start = session.observe().robot_state
    gap = float(np.min(np.linalg.norm(np.stack(states) - start, axis=1)))
    # ε below the drift: the drifted arm is outside the region, so the bridge must act (no 'stay')
    cfg = BridgeConfig(estimator="nearest", epsilon=0.5 * gap)
    plan = build_bridge(anchors, start, cfg)
    assert plan.needed
    snap = SessionSnapshot.take(session)
    saved = np.array(_posture_controller(session).initial_joint, copy=True)

    eef_only = execute_plan(session, plan, instruction="turn on the stove", record_images=False, posture=False,
                            retreat=0.0)
    snap.restore(session)
    full = execute_plan(session, plan, instruction="turn on the stove", record_images=False, posture=True, retreat=0.0)

    assert eef_only.position_error < 0.02 and full.position_error < 0.02  # the hand gets there either way
    assert full.posture_controlled and not eef_only.posture_controlled
    assert full.joint_error < 0.5 * eef_only.joint_error  # only posture control closes the joint gap
    np.testing.assert_array_equal(_posture_controller(session).initial_joint, saved)  # the next policy's own


def test_a_session_without_a_posture_controller_gets_the_eef_servo_only() -> None:
    from bridge.execution import _posture_controller

    class Plain:  # e.g. a remote or recorded session: no robosuite controller behind it
        pass

    assert _posture_controller(Plain()) is None


def test_retreat_backs_out_along_the_hands_approach_axis() -> None:
    from scipy.spatial.transform import Rotation

    from bridge.execution import _retreat_pose

    state = np.zeros(16)
    state[7:10] = [0.1, 0.0, 1.0]
    # top-down grasp: site z points down (world -z), so backing out goes straight up
    state[10:14] = Rotation.from_euler("x", 180, degrees=True).as_quat()
    np.testing.assert_allclose(_retreat_pose(state, 0.06).pos, [0.1, 0.0, 1.06], atol=1e-9)
    # a horizontal grasp toward +x (site z along world +x): backing out goes toward -x, same height
    state[10:14] = Rotation.from_euler("y", 90, degrees=True).as_quat()
    np.testing.assert_allclose(_retreat_pose(state, 0.06).pos, [0.04, 0.0, 1.0], atol=1e-9)
