"""Motion primitives: frames, the proportional pose law, and stepping through the executor.

The closed-loop behaviour on real MuJoCo is covered by test_expert.py; here the maths and the
generator protocol are checked against a kinematic stand-in that integrates the action exactly.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from policies import primitives as P
from sim.types import ROBOT_STATE_DIM, Observation


def _obs(pos, quat, fingers=(0.04, -0.04)) -> Observation:
    state = np.zeros(ROBOT_STATE_DIM)
    state[7:10] = pos
    state[10:14] = quat
    state[14:16] = fingers
    return Observation(step=0, robot_state=state, perception={})


def test_top_down_frame_points_down_with_fingers_along_world_y():
    R = Rotation.from_quat(P.top_down_quat()).as_matrix()
    assert np.allclose(R[:, 2], [0, 0, -1], atol=1e-9)  # site z down
    assert np.allclose(R[:, 0], [0, 1, 0], atol=1e-9)  # fingers separate along world +y


def test_yawed_top_down_turns_fingers_about_world_z():
    R = Rotation.from_quat(P.top_down_quat(np.pi / 2)).as_matrix()
    assert np.allclose(R[:, 0], [-1, 0, 0], atol=1e-9)
    assert np.allclose(R[:, 2], [0, 0, -1], atol=1e-9)


def test_horizontal_frame_approaches_along_requested_heading_with_vertical_fingers():
    R = Rotation.from_quat(P.horizontal_quat(-np.pi / 2)).as_matrix()
    assert np.allclose(R[:, 2], [0, -1, 0], atol=1e-9)
    assert abs(R[2, 0]) > 0.99  # fingers separate vertically, to close around a horizontal bar
    R0 = Rotation.from_quat(P.horizontal_quat(0.0)).as_matrix()
    assert np.allclose(R0[:, 2], [1, 0, 0], atol=1e-9)


def test_a_level_fingered_horizontal_frame_keeps_its_heading_and_separates_the_fingers_sideways():
    R = Rotation.from_quat(P.horizontal_quat(np.pi / 2, fingers_level=True)).as_matrix()
    assert np.allclose(R[:, 2], [0, 1, 0], atol=1e-9)
    assert abs(R[2, 0]) < 1e-9 and abs(R[2, 1]) > 0.99  # finger travel horizontal: the hand its thickness tall


def test_pose_action_is_proportional_then_clipped():
    cur = P.Pose(np.zeros(3), P.top_down_quat())
    near = P.pose_action(cur, cur.moved(dx=0.01), gripper=-1.0)
    assert np.allclose(near[:3], [0.2, 0, 0])  # 1 cm error -> the goal exactly on target (0.05 m/unit)
    far = P.pose_action(cur, cur.moved(dx=0.3, dy=0.4), gripper=1.0)
    assert np.isclose(np.linalg.norm(far[:3]), 1.0)
    assert np.allclose(far[:3] / np.linalg.norm(far[:3]), [0.6, 0.8, 0])
    assert far[6] == 1.0 and np.allclose(far[3:6], 0)


def test_rotation_error_is_world_frame_axis_angle():
    a = P.top_down_quat(0.0)
    b = P.top_down_quat(0.3)
    err = P.rotation_error(a, b)
    assert np.allclose(err, [0, 0, 0.3], atol=1e-9)


def test_eef_pose_and_finger_opening_read_the_robot_state_layout():
    o = _obs([0.1, 0.2, 1.0], P.top_down_quat(), fingers=(0.03, -0.03))
    pose = P.eef_pose(o.robot_state)
    assert np.allclose(pose.pos, [0.1, 0.2, 1.0])
    assert np.isclose(P.finger_opening(o.robot_state), 0.06)


def _integrate(executor: P.MotionExecutor, obs: Observation, limit: int = 2000) -> tuple[int, Observation]:
    """Kinematic stand-in: the hand moves exactly by the commanded delta each step."""
    steps = 0
    while (a := executor.act(obs)) is not None:
        steps += 1
        assert steps < limit
        pose = P.eef_pose(obs.robot_state)
        pos = pose.pos + a[:3] * P.POS_SCALE
        quat = (Rotation.from_rotvec(a[3:6] * P.ROT_SCALE) * pose.rotation).as_quat()
        f = 0.04 if a[6] < 0 else 0.01  # the fingers stop on an object 2 cm wide
        obs = _obs(pos, quat, fingers=(f, -f))
    return steps, obs


def test_move_to_reaches_target_and_executor_reports_done():
    start = _obs([0.0, 0.0, 1.2], P.top_down_quat())
    ctx = P.MotionContext(start)
    target = P.top_down_pose([0.1, -0.05, 1.0], yaw=0.4)
    ex = P.MotionExecutor(ctx, P.move_to(ctx, target))
    steps, end = _integrate(ex, start)
    assert ex.done and ex.result is True
    assert np.linalg.norm(P.eef_pose(end.robot_state).pos - target.pos) <= 0.01
    assert 3 <= steps < 60
    assert ex.act(end) is None


def _integrate_over_floor(executor: P.MotionExecutor, obs: Observation, floor: float) -> tuple[int, Observation]:
    """The kinematic stand-in over something the hand cannot go below (a bottle's cap under the palm)."""
    steps = 0
    while (a := executor.act(obs)) is not None:
        steps += 1
        assert steps < 2000
        pose = P.eef_pose(obs.robot_state)
        pos = pose.pos + a[:3] * P.POS_SCALE
        pos[2] = max(pos[2], floor)
        obs = _obs(pos, pose.quat)
    return steps, obs


def test_a_blocked_servo_ends_once_the_hand_has_stopped_when_the_context_asks():
    start = _obs([0.0, 0.0, 1.1], P.top_down_quat())
    target = P.top_down_pose([0.0, 0.0, 1.0])
    ctx = P.MotionContext(start, stall_window=3)
    ex = P.MotionExecutor(ctx, P.move_to(ctx, target, pos_tol=0.005, max_steps=80))
    steps, end = _integrate_over_floor(ex, start, floor=1.03)
    assert ex.result is False and "stopped short" in ctx.log[-1]
    assert P.eef_pose(end.robot_state).pos[2] == 1.03
    assert steps <= 10  # a few steps down, then 3 without moving, not the 80 of the timeout
    # without a window the same servo presses on to its timeout, as it did
    ctx = P.MotionContext(start)
    ex = P.MotionExecutor(ctx, P.move_to(ctx, target, pos_tol=0.005, max_steps=80))
    steps, _ = _integrate_over_floor(ex, start, floor=1.03)
    assert ex.result is False and steps == 80 and "timed out" in ctx.log[-1]
    # free motion is not mistaken for a stop: the same window reaches an unobstructed target
    ctx = P.MotionContext(start, stall_window=3)
    ex = P.MotionExecutor(ctx, P.move_to(ctx, P.top_down_pose([0.1, -0.05, 1.0], yaw=0.4), max_steps=80))
    _integrate(ex, start)
    assert ex.result is True


def test_pick_and_place_goes_up_to_safe_height_before_crossing():
    start = _obs([-0.2, 0.0, 1.18], P.top_down_quat())
    ctx = P.MotionContext(start)
    grasp = P.top_down_pose([0.0, -0.1, 0.94])
    place_at = P.top_down_pose([0.1, 0.2, 0.96])
    ex = P.MotionExecutor(ctx, P.pick_and_place(ctx, grasp, place_at))
    obs = start
    trace = []
    while (a := ex.act(obs)) is not None:
        pose = P.eef_pose(obs.robot_state)
        trace.append((pose.pos.copy(), a[6]))
        pos = pose.pos + a[:3] * P.POS_SCALE
        quat = (Rotation.from_rotvec(a[3:6] * P.ROT_SCALE) * pose.rotation).as_quat()
        f = 0.04 if a[6] < 0 else 0.01
        obs = _obs(pos, quat, fingers=(f, -f))
    assert ex.result is True
    closed = [p for p, g in trace if g > 0]
    assert closed, "the gripper never closed"
    # While carrying, any xy travel away from the grasp point happens at (or above) the safe height.
    carried_far = [p for p in closed if np.linalg.norm(p[:2] - grasp.pos[:2]) > 0.05
                   and np.linalg.norm(p[:2] - place_at.pos[:2]) > 0.05]
    assert carried_far and min(p[2] for p in carried_far) >= P.Clearance().safe_z - 0.03
    final = P.eef_pose(obs.robot_state).pos
    assert final[2] > place_at.pos[2] + 0.05  # retreated upward after release
