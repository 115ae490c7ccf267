"""run_policy: outcome, failure reasons, recording, progress, cancellation, emergency stop."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from lab.expert.expert import PrivilegedExpert
from policies.runner import run_policy
from policies.safety import SafetyFilter
from sim.subtasks import Subtask

from .fakes import GiveUpPolicy, HoldPolicy, PickPlaceOnlyPolicy

pytestmark = pytest.mark.sim
BOWL_ON_PLATE = Subtask("pick_place_on", "akita_black_bowl_1", "plate_1", "put the bowl on the plate")
OPEN_MIDDLE = Subtask("open", "wooden_cabinet_1_middle_region", None, "open the middle drawer")


def test_out_of_competence_is_reported_before_any_step(fresh):
    before = fresh.observe().step
    r = run_policy(fresh, PickPlaceOnlyPolicy(), OPEN_MIDDLE, max_steps=50)
    assert not r.success and r.failure_reason == "out_of_competence" and r.steps == 0
    assert "pick_place_on" in r.message
    assert fresh.observe().step == before and r.trajectory is None


def test_budget_running_out_is_a_timeout(fresh):
    r = run_policy(fresh, HoldPolicy(), BOWL_ON_PLATE, max_steps=5)
    assert (r.success, r.steps, r.failure_reason) == (False, 5, "timeout")
    assert r.terminal_robot_state.shape == (16,)


def test_policy_that_stops_without_the_goal_is_reported_as_such(fresh):
    r = run_policy(fresh, GiveUpPolicy(), BOWL_ON_PLATE, max_steps=50)
    assert (r.success, r.steps, r.failure_reason) == (False, 0, "policy_done_without_success")

    class Explains(GiveUpPolicy):  # a policy that knows why it stopped (TAMP: the failed plan step)
        failure_reason = "(pick akita_black_bowl_1 table) failed: the hand closed on nothing"

    r = run_policy(fresh, Explains(), BOWL_ON_PLATE, max_steps=50)
    assert r.failure_reason == "policy_done_without_success" and "the hand closed on nothing" in r.message


def test_cancellation_is_checked_every_step(fresh):
    calls = {"n": 0}

    def cancelled() -> bool:
        calls["n"] += 1
        return calls["n"] > 3

    r = run_policy(fresh, HoldPolicy(), BOWL_ON_PLATE, max_steps=100, cancelled=cancelled)
    assert r.failure_reason == "cancelled" and r.steps == 3


def test_emergency_stop_ends_the_rollout(fresh):
    stop = threading.Event()
    stop.set()
    r = run_policy(fresh, HoldPolicy(), BOWL_ON_PLATE, max_steps=100, safety=SafetyFilter(estop=stop))
    assert r.failure_reason == "emergency_stop" and r.steps == 0


def test_successful_rollout_is_recorded_for_memory_with_sparse_images(fresh):
    seen: list[tuple[int, int]] = []
    r = run_policy(fresh, PrivilegedExpert(fresh), OPEN_MIDDLE, max_steps=300,
                   progress=lambda d, t, m: seen.append((d, t)), record_images_every=25)
    assert r.success and r.failure_reason is None
    traj = r.trajectory
    assert traj is not None
    traj.validate()  # the memory store's own input check
    assert traj.success and traj.skill == "open" and traj.policy == "privileged_expert"
    assert len(traj.nodes) == r.steps + 1
    with_images = [n.extra["step"] for n in traj.nodes if n.image is not None]
    assert with_images == list(range(0, r.steps + 1, 25))
    assert traj.nodes[0].image.shape == (64, 64, 3) and traj.nodes[0].image.dtype == np.uint8
    assert all(b.t >= a.t for a, b in zip(traj.nodes, traj.nodes[1:], strict=False))
    assert traj.context["scene"] == "put_the_bowl_on_the_plate" and traj.context["perturbation"] == "none"
    assert seen and seen[0] == (10, 300) and all(t == 300 for _, t in seen)


def test_perception_driven_policy_built_on_the_primitives_succeeds(fresh):
    r = run_policy(fresh, PickPlaceOnlyPolicy(), BOWL_ON_PLATE, max_steps=400, record=False)
    assert r.success, r.message


def test_finish_steps_let_the_policy_release_after_the_goal_holds(fresh):
    from policies.primitives import finger_opening

    r = run_policy(fresh, PrivilegedExpert(fresh), BOWL_ON_PLATE, max_steps=400, record=False, finish_steps=80)
    assert r.success and "reached at step" in r.message
    assert finger_opening(r.terminal_robot_state) > 0.06  # the hand let go of the bowl
    assert fresh.evaluate([BOWL_ON_PLATE.predicate])[0].satisfied


def test_a_policy_whose_motion_ends_by_itself_may_ask_for_a_longer_wrap_up(fresh):
    """TAMP declares ``finish_steps``: a caller's short wrap-up (meant for policies that never stop)
    must not leave the object in its closed hand."""
    from policies.primitives import finger_opening

    class FinishingExpert(PrivilegedExpert):
        finish_steps = 80

    r = run_policy(fresh, FinishingExpert(fresh), BOWL_ON_PLATE, max_steps=400, record=False, finish_steps=1)
    assert r.success and finger_opening(r.terminal_robot_state) > 0.06


def test_a_goal_that_already_holds_asks_no_policy_and_takes_no_step(fresh):
    assert run_policy(fresh, PrivilegedExpert(fresh), BOWL_ON_PLATE, max_steps=400, record=False,
                      finish_steps=80).success
    before = fresh.observe().step

    class Untouchable(HoldPolicy):
        def check(self, subtask, obs):
            raise AssertionError("a policy was asked although the goal already held")

    r = run_policy(fresh, Untouchable(), BOWL_ON_PLATE, max_steps=50)
    assert (r.success, r.steps, r.failure_reason) == (True, 0, None) and "already held" in r.message
    assert fresh.observe().step == before and r.trajectory is None
