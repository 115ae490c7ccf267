"""Small real policies for the tests (fakes, not mocks): each acts only on the Observation it gets.

``HoldPolicy`` and its children declare nothing optional (the base's defaults: no competence check,
no cameras, no wrap-up); ``PickPlaceOnlyPolicy`` checks its competence before acting. ``ArmAtHome``
is the kinematic fake scene for runner tests that need no MuJoCo; ``cabinet_scene_obs`` an Observation
of bowls and a turned cabinet for the scene-token adapter and bc_libero."""

from __future__ import annotations

import numpy as np

from core.errors import OutOfCompetence
from policies import primitives as P
from policies.port import Policy
from sim.fake import FakeSession, get_task
from sim.subtasks import Subtask
from sim.types import ObjectPose, Observation, Perturbation

PANDA_HOME = np.array([0.0, 0.18, 0.0, -2.44, 0.0, 2.62, 0.79])  # LIBERO's default arm configuration


class ArmAtHome(FakeSession):
    """The kinematic fake scene (cube and plate) with the arm's joints where the safety filter's
    joint-limit guard lets the hand move, and no wall time charged per step."""

    def __init__(self, seed: int = 0, perturbation: Perturbation | None = None) -> None:
        super().__init__(get_task("put_the_cube_on_the_plate"), seed=seed, perturbation=perturbation,
                         step_cost_s=0.0)

    def _robot_state(self) -> np.ndarray:
        s = super()._robot_state()
        s[0:7] = PANDA_HOME
        return s


class HoldPolicy(Policy):
    """Keeps the hand where it is, forever (a policy that never finishes)."""

    name = "hold"

    def act(self, obs: Observation) -> np.ndarray | None:
        return np.array([0, 0, 0, 0, 0, 0, -1.0])


class PushDownPolicy(HoldPolicy):
    """Drives the hand straight down at full speed: what the workspace box exists for."""

    name = "push_down"

    def act(self, obs: Observation) -> np.ndarray | None:
        return np.array([0, 0, -1.0, 0, 0, 0, -1.0])


class GiveUpPolicy(HoldPolicy):
    """Finishes at once without doing anything."""

    name = "give_up"

    def act(self, obs: Observation) -> np.ndarray | None:
        return None


class PickPlaceOnlyPolicy(Policy):
    """Pick-and-place of a bowl from *perceived* poses with the shared primitives; refuses other skills
    before acting (the shape of a planner's competence check)."""

    name = "perceived_bowl_mover"

    def __init__(self) -> None:
        self._exec: P.MotionExecutor | None = None

    def check(self, subtask: Subtask, obs: Observation) -> None:
        if subtask.skill != "pick_place_on":
            raise OutOfCompetence(f"{self.name} only does pick_place_on, not {subtask.skill}")
        for name in (subtask.obj, subtask.target):
            if name not in obs.perception:
                raise OutOfCompetence(f"{self.name} does not perceive {name!r}")

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        bowl = obs.perception[subtask.obj].position
        assert subtask.target is not None
        target = obs.perception[subtask.target].position
        ctx = P.MotionContext(obs)
        # Rim grasp 4.2 cm toward the robot from the bowl's centre, fingers along world x.
        grasp = P.top_down_pose([bowl[0] - 0.042, bowl[1], bowl[2] + 0.041], yaw=np.pi / 2)
        place_at = P.top_down_pose([target[0] - 0.042, target[1], target[2] + 0.06], yaw=np.pi / 2)
        self._exec = P.MotionExecutor(ctx, P.pick_and_place(ctx, grasp, place_at))

    def act(self, obs: Observation) -> np.ndarray | None:
        assert self._exec is not None
        return self._exec.act(obs)


def cabinet_scene_obs(eef=(0.0, 0.0, 1.0)) -> Observation:
    """Two bowls (one with its box) and a wooden cabinet turned a quarter, its top drawer a little open."""
    robot = np.zeros(16)
    robot[7:10] = eef
    robot[13] = 1.0
    yaw = np.pi / 2  # the cabinet turned a quarter: its frame is not the world's
    per = {
        "akita_black_bowl_2": ObjectPose("akita_black_bowl_2", np.array([0.1, 0.2, 0.9]), np.array([0, 0, 0, 1.0])),
        "akita_black_bowl_1": ObjectPose("akita_black_bowl_1", np.array([0.1, -0.2, 0.9]), np.array([0, 0, 0, 1.0]),
                                         np.array([[-0.05, -0.05, 0], [0.05, 0.05, 0.04]])),
        "wooden_cabinet_1": ObjectPose("wooden_cabinet_1", np.array([0.0, 0.3, 0.9]),
                                       np.array([0, 0, np.sin(yaw / 2), np.cos(yaw / 2)])),
    }
    return Observation(0, robot, per, articulation={"wooden_cabinet_1_top_level": -0.1,
                                                    "wooden_cabinet_1_middle_level": 0.0})
