"""The hinged-door primitive against a kinematic stand-in (the hand moves exactly by each action).

On real MuJoCo the same motion closes LIBERO's microwave (test_expert_door.py); here the geometry is
checked: the hand comes down beside the door, then follows the contact point's arc about the hinge.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from policies import primitives as P
from policies.primitives_door import door_yaw, swing_door
from sim.types import ROBOT_STATE_DIM, Observation


def _obs(pos, quat) -> Observation:
    state = np.zeros(ROBOT_STATE_DIM)
    state[7:10] = pos
    state[10:14] = quat
    state[14:16] = (0.01, -0.01)
    return Observation(step=0, robot_state=state, perception={})


def _run(motion_factory, start: Observation) -> tuple[list[np.ndarray], P.MotionExecutor]:
    ctx = P.MotionContext(start)
    ex = P.MotionExecutor(ctx, motion_factory(ctx))
    obs, trace = start, []
    while (a := ex.act(obs)) is not None:
        assert len(trace) < 3000
        pose = P.eef_pose(obs.robot_state)
        trace.append(pose.pos.copy())
        pos = pose.pos + a[:3] * P.POS_SCALE
        quat = (Rotation.from_rotvec(a[3:6] * P.ROT_SCALE) * pose.rotation).as_quat()
        obs = _obs(pos, quat)
    trace.append(P.eef_pose(obs.robot_state).pos.copy())
    return trace, ex


def test_door_yaw_lays_the_hand_along_the_door_turning_the_wrist_least():
    cur = P.top_down_quat(0.0)  # site x along world +y
    # A door along world +y: the hand's long axis along it needs no turn at all.
    assert abs(door_yaw(np.array([0.0, 1.0, 0.0]), cur)) < 1e-9
    # Along -y is the same line: still no turn (the hand is symmetric), not a half turn.
    assert abs(door_yaw(np.array([0.0, -1.0, 0.0]), cur)) < 1e-9
    yaw = door_yaw(np.array([1.0, 0.0, 0.0]), cur)
    assert np.isclose(abs(yaw), np.pi / 2)


def test_swing_door_follows_the_contact_arc_about_the_hinge_to_the_closing_angle():
    hinge = np.array([0.0, -0.2, 1.0])
    axis = np.array([0.0, 0.0, 1.0])
    contact = hinge + np.array([0.13, 0.03, 0.06])
    radial = (contact - hinge) * [1, 1, 0]
    push = np.cross(axis, radial / np.linalg.norm(radial))
    angle = 1.5
    start = _obs([-0.2, 0.0, 1.17], P.top_down_quat())
    trace, ex = _run(lambda c: swing_door(c, hinge, axis, contact, push, angle, clear_z=1.15), start)
    assert ex.done and ex.result is True
    r_contact = np.linalg.norm(radial)
    # The pushing phase stays on the contact's arc (radius and height) ...
    on_arc = [p for p in trace if abs(p[2] - contact[2]) < 0.004
              and abs(np.linalg.norm((p - hinge)[:2]) - r_contact) < 0.01]
    assert len(on_arc) > 10
    # ... and ends where the contact point has turned through the whole angle.
    end_expected = hinge + Rotation.from_rotvec(axis * angle).apply(contact - hinge)
    assert min(np.linalg.norm(p - end_expected) for p in on_arc) < 0.008
    # The hand came down to the door only once it was over open air beside it (never low far away).
    first_low = next(i for i, p in enumerate(trace) if p[2] < 1.14)
    assert np.linalg.norm(trace[first_low][:2] - (contact - push * 0.04)[:2]) < 0.03
    assert trace[-1][2] > 1.15  # lifted clear at the end
