"""The narrow port of a simulator session, as every other package sees it.

`sim.session.LiberoSession` implements it over LIBERO; tests may register small fakes of it.
Actions are OSC_POSE deltas: 7 floats in [-1, 1] = (dx, dy, dz, dax, day, daz, gripper),
scaled by the controller to 0.05 m and 0.5 rad per unit; gripper +1 closes, -1 opens.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from sim.types import GoalStatus, ObjectPose, Observation, Perturbation, PredicateStatus, SceneNames, TaskSpec

ACTION_DIM = 7
CONTROL_HZ = 20


@runtime_checkable
class SimSession(Protocol):
    session_id: str
    task: TaskSpec
    seed: int
    perturbation: Perturbation | None

    @property
    def instruction(self) -> str:
        """The instruction as the agent is given it (paraphrased under a language perturbation)."""

    def reset(self, seed: int | None = None, init_state: int | None = None) -> Observation: ...

    def observe(self, cameras: tuple[str, ...] = (), size: int = 128) -> Observation: ...

    def film_frame(self, camera: str, size: int) -> Observation:
        """A frame for a film: the robot state and ``camera``'s image, with no perception, drawn from no
        generator the episode observes with (sensor noise on a film frame comes from the film's own), so
        filming an episode changes nothing it sees."""

    def step(self, action: np.ndarray) -> Observation: ...

    def goal_status(self) -> GoalStatus: ...

    @property
    def goal_first_held_at(self) -> int | None:
        """The first step after which the task's whole goal held, whatever came after (LIBERO's protocol
        ends an episode there, its ``done``); None while it never has. For the evaluator only: no tool
        shows it."""

    def evaluate(self, predicates: list[str]) -> list[PredicateStatus]:
        """Truth of arbitrary BDDL-style predicates, e.g. '(Open wooden_cabinet_1_top_region)'."""

    def object_names(self) -> list[str]: ...

    def region_positions(self) -> dict[str, np.ndarray]:
        """Where each named region of the scene is (table zones, drawer interiors, fixture tops): the
        scene's map of named places, as a semantic map would give it."""

    def scene_names(self) -> SceneNames:
        """What each name of the scene is (movable object, fixture, region; which are articulated)."""

    def region_names(self) -> list[str]:
        """Named regions usable as predicate targets, by the names this session reports (a fixture's own,
        or a neutral zone name: never one made from a task's goal)."""

    def articulation_model(self) -> dict[str, dict[str, list[float]]]:
        """Each articulated joint's state ranges ("open", "closed", "on", ...) from its fixture's model."""

    def articulation_geometry(self) -> dict[str, dict[str, Any]]:
        """Each articulated joint's kinematics from its fixture's model: kind (slide / hinge), world axis,
        limits."""

    def table(self) -> ObjectPose | None:
        """The table the scene is set on, as perception sees it (origin and box), or None without one."""

    def ground_truth(self) -> dict[str, Any]:
        """Privileged simulator state (true poses, joint values). For the demo expert and tests only:
        no tool returns it."""

    def close(self) -> None: ...
