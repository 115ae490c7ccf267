"""The recording wrapper: node 0 at reset, then one node per step holding the state the session
returned and the (filtered) action that led there, a frame every k steps, the rollout's context; no
trajectory for a policy that was never reset. On the kinematic fake scene."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import OutOfCompetence
from policies.port import Policy
from policies.recording import IMAGE_CAMERA, IMAGE_SIZE, RecordingPolicy
from policies.runner import run_policy
from policies.safety import SafePolicy, SafetyFilter
from sim.subtasks import Subtask
from sim.types import Observation, Perturbation

from .fakes import ArmAtHome

CUBE = Subtask("pick_place_on", "cube_1", "plate_1", "put the cube on the plate")


class Stepped(ArmAtHome):
    """The fake scene, keeping every action it was stepped with and every observation it returned."""

    def __init__(self, seed: int = 0, perturbation: Perturbation | None = None) -> None:
        self.actions: list[np.ndarray] = []
        self.returned: list[Observation] = []
        super().__init__(seed=seed, perturbation=perturbation)

    def step(self, action: np.ndarray) -> Observation:
        self.actions.append(np.array(action, float))
        self.returned.append(super().step(action))
        return self.returned[-1]


class Scripted(Policy):
    """Plays a fixed list of actions, then finishes."""

    name = "scripted"

    def __init__(self, actions: list[list[float]]) -> None:
        self.script = [np.array(a, float) for a in actions]

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        self.left = list(self.script)

    def act(self, obs: Observation) -> np.ndarray | None:
        return self.left.pop(0) if self.left else None


# four steps down, one oversize step the filter caps, three up with the hand closed
SCRIPT = ([[0.3, 0.0, -0.2, 0, 0, 0, -1.0]] * 4 + [[3.0, 4.0, 0.0, 0, 0, 0, 1.0]]
          + [[0, 0, 0.5, 0, 0, 0, 1.0]] * 3)


def test_each_node_is_the_state_an_action_led_to_with_that_action() -> None:
    s = Stepped(seed=2)
    start = s.observe().perception["cube_1"]
    r = run_policy(s, Scripted(SCRIPT), CUBE, max_steps=50, record_images_every=3)
    traj = r.trajectory
    assert traj is not None and r.steps == len(SCRIPT) == len(s.actions)
    traj.validate()  # the memory store's own input check
    assert len(traj.nodes) == r.steps + 1
    first = traj.nodes[0]
    assert first.extra == {"step": 0, "obj_pos": [round(float(v), 5) for v in start.position],
                           "obj_quat": [round(float(v), 5) for v in start.quaternion]}
    for k, (node, action, obs) in enumerate(zip(traj.nodes[1:], s.actions, s.returned, strict=True), start=1):
        assert node.extra == {"step": k, "action": [round(float(v), 5) for v in action]}
        assert np.array_equal(node.robot_state, obs.robot_state)
    assert all(n.instruction == CUBE.instruction for n in traj.nodes)
    assert [n.extra["step"] for n in traj.nodes if n.image is not None] == [0, 3, 6]
    assert first.image is not None and first.image.shape == (IMAGE_SIZE, IMAGE_SIZE, 3)
    assert first.image.dtype == np.uint8
    assert all(b.t >= a.t for a, b in zip(traj.nodes, traj.nodes[1:], strict=False))
    assert (traj.policy, traj.skill, traj.success) == ("scripted", "pick_place_on", False)
    assert traj.context == {"scene": "put_the_cube_on_the_plate", "suite": "fake",
                            "objects": ["cube_1", "plate_1"], "perturbation": "none", "seed": 2}


def test_the_recorded_action_is_the_one_the_safety_filter_let_through() -> None:
    s = Stepped()
    r = run_policy(s, Scripted(SCRIPT), CUBE, max_steps=50)
    assert r.trajectory is not None
    clipped = r.trajectory.nodes[5].extra["action"]  # the oversize [3, 4, 0] step, capped to norm 1
    assert clipped[:3] == [0.6, 0.8, 0.0] and np.allclose(s.actions[4][:3], [0.6, 0.8, 0.0])
    assert r.safety["by_reason"]["max_step"] == 1


def test_the_recorder_driven_by_hand_records_what_the_runner_records() -> None:
    """The wrapper is all of the recording: driven as its docstring shows, it gives the runner's nodes."""
    by_runner = run_policy(Stepped(seed=1), Scripted(SCRIPT), CUBE, max_steps=50,
                           record_images_every=2).trajectory
    s = Stepped(seed=1)
    recorder = RecordingPolicy(SafePolicy(Scripted(SCRIPT), SafetyFilter()), s, record_images_every=2)
    obs = s.observe()
    recorder.reset(CUBE, obs)
    while (action := recorder.act(obs)) is not None:
        obs = s.step(action)
        recorder.stepped(obs)
    by_hand = recorder.trajectory(success=False)
    assert by_runner is not None and by_hand is not None
    assert len(by_hand.nodes) == len(by_runner.nodes) == len(SCRIPT) + 1
    for a, b in zip(by_hand.nodes, by_runner.nodes, strict=True):
        assert a.extra == b.extra and np.array_equal(a.robot_state, b.robot_state)
        if a.image is None or b.image is None:
            assert a.image is None and b.image is None
        else:
            assert np.array_equal(a.image, b.image)
    assert by_hand.context == by_runner.context


def test_a_perturbed_scene_tags_the_rollout_with_its_perturbation() -> None:
    s = Stepped(perturbation=Perturbation("sensor_noise", 0.5))
    r = run_policy(s, Scripted(SCRIPT[:2]), CUBE, max_steps=50)
    assert r.trajectory is not None and r.trajectory.context["perturbation"] == "sensor_noise"


def test_a_policy_that_is_never_reset_leaves_no_trajectory() -> None:
    class Refuses(Scripted):
        def check(self, subtask: Subtask, obs: Observation) -> None:
            raise OutOfCompetence("no model of a cube")

    class FailsToPlan(Scripted):
        def reset(self, subtask: Subtask, obs: Observation) -> None:
            raise OutOfCompetence("no plan")

    refused = run_policy(Stepped(), Refuses(SCRIPT), CUBE, max_steps=50)
    unplanned = run_policy(Stepped(), FailsToPlan(SCRIPT), CUBE, max_steps=50)
    assert (refused.failure_reason, refused.trajectory) == ("out_of_competence", None)
    assert (unplanned.failure_reason, unplanned.steps, unplanned.trajectory) == ("out_of_competence", 0, None)
    recorder = RecordingPolicy(Scripted(SCRIPT), Stepped())
    assert recorder.trajectory(success=False) is None


@pytest.mark.parametrize("every", [0, 1])
def test_frames_are_rendered_only_when_asked(every: int) -> None:
    r = run_policy(Stepped(), Scripted(SCRIPT[:3]), CUBE, max_steps=50, record_images_every=every)
    assert r.trajectory is not None
    assert [n.image is not None for n in r.trajectory.nodes] == [bool(every)] * 4
    assert IMAGE_CAMERA == "agentview"
