"""Bridge execution without a simulator: the no-op plan, and the over-not-through transit path."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bridge.targets import BridgeConfig, build_bridge
from lab.bench.synthetic_banks import anchors_at_phase, make_bank, state_at
from sim.types import Observation


@pytest.fixture(scope="module")
def anchors():
    return anchors_at_phase(make_bank(n_traj=12, length=60, seed=0), 0.5, k=8)


class CountingSession:
    """Answers observe() with a fixed state and counts step() calls: a plan that needs no bridge must
    never step the robot."""

    def __init__(self, state: np.ndarray):
        self.state, self.steps = state, 0

    def observe(self, cameras: tuple[str, ...] = ()) -> Observation:
        return Observation(self.steps, self.state.copy(), {})

    def step(self, action: np.ndarray) -> Observation:
        self.steps += 1
        return self.observe()


def test_a_plan_that_needs_no_bridge_moves_nothing(anchors) -> None:
    from bridge.execution import execute_plan

    a = anchors[0]
    s_t = a.states[a.anchor_index + 4].copy()
    plan = build_bridge(anchors, s_t, BridgeConfig(seed=0))
    assert not plan.needed
    session = CountingSession(s_t)
    done = execute_plan(session, plan, instruction="next", record_images=False)
    assert session.steps == 0 and done.steps == 0 and done.reached
    assert any("no bridge needed" in line for line in done.log)


def test_a_distant_target_is_reached_over_the_scene_not_through_it(anchors) -> None:
    from bridge.execution import _retreat_pose, _transit

    s_t = state_at(0.0)
    s_t[0:7] += 0.3
    plan = build_bridge(anchors, s_t, BridgeConfig(seed=0))
    target = plan.target_state.copy()
    target[7:10] = [0.05, -0.02, 0.95]  # low, 30 cm across from where the hand starts
    start_state = s_t.copy()
    start_state[7:10] = [-0.25, 0.05, 1.09]  # e.g. at an open drawer's handle
    plan = dataclasses.replace(plan, target_state=target)
    start = _retreat_pose(start_state, 0.0)
    up, across, down = _transit(start, plan, n=3, lift=0.08, min_lateral=0.05)
    np.testing.assert_allclose(up.pos, [-0.25, 0.05, 1.17], atol=1e-9)  # straight up first
    np.testing.assert_allclose(across.pos, [0.05, -0.02, 1.17], atol=1e-9)  # across at that height
    np.testing.assert_allclose(down.pos, target[7:10], atol=1e-9)  # then down onto s*


def test_a_near_target_follows_the_plans_straight_path(anchors) -> None:
    from bridge.execution import _retreat_pose, _transit, _waypoints

    s_t = state_at(0.0)
    s_t[0:7] += 0.3
    plan = build_bridge(anchors, s_t, BridgeConfig(seed=0))
    start_state = s_t.copy()
    start_state[7:10] = plan.target_state[7:10] + [0.02, 0.0, 0.1]  # 2 cm across, 10 cm above
    got = _transit(_retreat_pose(start_state, 0.0), plan, n=3, lift=0.08, min_lateral=0.05)
    want = _waypoints(plan, 3)
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g.pos, w.pos)
