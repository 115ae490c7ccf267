"""A small *real* stand-in for a LIBERO session: a kinematic tabletop with one gripper, a cube and a plate.

It implements the `sim.port.SimSession` protocol honestly (the cube moves only when grasped, the goal
predicate is computed from the state), so transport and session-tool tests run in milliseconds
without MuJoCo. It is registered as the suite ``fake`` when ``ROBOHARNESS_FAKE_SIM=1`` (settings
``fake_sim``); it is never used for a reported robotics figure.
"""

from __future__ import annotations

import re
import time
import uuid
from typing import Any

import numpy as np

from core.errors import InvalidInput, SimulationError, UnknownTask
from sim.port import ACTION_DIM
from sim.types import (
    CAMERAS,
    ROBOT_STATE_DIM,
    GoalStatus,
    ObjectPose,
    Observation,
    Perturbation,
    PredicateStatus,
    SceneNames,
    TaskSpec,
)

SUITE = "fake"
_METRES_PER_UNIT = 0.013  # free-space OSC_POSE displacement per step at a = 1 (see FACTS.md)
_TABLE_Z = 0.90
_GRASP_RADIUS = 0.03
# Wall time one step costs. A physics step of LIBERO costs ~20 ms; the fake charges 1 ms so that long
# tools (progress, cancellation) behave like real ones, just 20x faster.
STEP_COST_S = 0.001

TASKS: tuple[TaskSpec, ...] = (
    TaskSpec(SUITE, "put_the_cube_on_the_plate", "put the cube on the plate", "<kinematic>", 0,
             stages=(("(On cube_1 plate_1)",),), notes="kinematic fake scene for transport tests"),
    TaskSpec(SUITE, "lift_the_cube", "lift the cube", "<kinematic>", 1,
             stages=(("(Lifted cube_1)",),), notes="kinematic fake scene for transport tests"),
)


def list_tasks() -> list[TaskSpec]:
    return list(TASKS)


def get_task(name_or_index: str | int) -> TaskSpec:
    if isinstance(name_or_index, int) or (isinstance(name_or_index, str) and name_or_index.isdigit()):
        i = int(name_or_index)
        if 0 <= i < len(TASKS):
            return TASKS[i]
        raise UnknownTask(str(name_or_index), [t.name for t in TASKS], field="task")
    for t in TASKS:
        if t.name == name_or_index:
            return t
    raise UnknownTask(str(name_or_index), [t.name for t in TASKS], field="task")


class FakeSession:
    """Kinematic session: eef integrates the action, the cube follows a closed gripper near it."""

    def __init__(self, task: TaskSpec, seed: int = 0, init_state: int | None = None,
                 perturbation: Perturbation | None = None, session_id: str | None = None,
                 step_cost_s: float = STEP_COST_S):
        self.step_cost_s = step_cost_s
        self.session_id = session_id or uuid.uuid4().hex[:12]
        self.task = task
        self.seed = seed
        self.perturbation = perturbation
        self._closed = False
        self.reset(seed, init_state)

    @property
    def instruction(self) -> str:
        if self.perturbation is not None and self.perturbation.category == "language":
            return f"please {self.task.instruction}, thank you"
        return self.task.instruction

    def reset(self, seed: int | None = None, init_state: int | None = None) -> Observation:
        self._check_open()
        if seed is not None:
            self.seed = seed
        rng = np.random.default_rng([self.seed, init_state or 0])
        self._step = 0
        self._held_at: int | None = None
        self._eef = np.array([-0.1, 0.0, 1.10])
        self._grip = -1.0  # -1 open, +1 closed
        self._cube = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.15, -0.05), _TABLE_Z + 0.02])
        self._plate = np.array([rng.uniform(-0.05, 0.05), rng.uniform(0.05, 0.15), _TABLE_Z + 0.005])
        self._held = False
        noise = 0.0 if self.perturbation is None or self.perturbation.category != "sensor_noise" else (
            0.02 * self.perturbation.severity)
        self._noise = noise
        self._rng = rng
        return self.observe()

    def _check_open(self) -> None:
        if self._closed:
            raise SimulationError(f"session {self.session_id} is closed")

    def _robot_state(self) -> np.ndarray:
        s = np.zeros(ROBOT_STATE_DIM)
        s[7:10] = self._eef
        s[10:14] = (1.0, 0.0, 0.0, 0.0)
        finger = 0.04 if self._grip < 0 else (0.026 if self._held else 0.001)
        s[14:16] = (finger, -finger)
        return s

    def film_frame(self, camera: str, size: int) -> Observation:
        self._check_open()
        if camera not in CAMERAS:
            raise InvalidInput(f"unknown camera {camera!r}; one of {CAMERAS}", field="camera")
        return Observation(self._step, self._robot_state(), {}, {camera: self._render(size, wrist=(camera == "wrist"))},
                           {})

    def observe(self, cameras: tuple[str, ...] = (), size: int = 128) -> Observation:
        self._check_open()
        for cam in cameras:
            if cam not in CAMERAS:
                raise InvalidInput(f"unknown camera {cam!r}; one of {CAMERAS}", field="cameras")
        perception = {
            "cube_1": ObjectPose("cube_1", self._cube + self._rng.normal(0, self._noise, 3) if self._noise else
                                 self._cube.copy(), np.array([0.0, 0.0, 0.0, 1.0])),
            "plate_1": ObjectPose("plate_1", self._plate.copy(), np.array([0.0, 0.0, 0.0, 1.0])),
        }
        images = {cam: self._render(size, wrist=(cam == "wrist")) for cam in cameras}
        return Observation(self._step, self._robot_state(), perception, images, {})

    def _render(self, size: int, wrist: bool) -> np.ndarray:
        """A top-down orthographic picture: table grey, plate white disc, cube red, gripper blue."""
        img = np.full((size, size, 3), 90, np.uint8)
        half = 0.3 if not wrist else 0.12
        centre = np.zeros(2) if not wrist else self._eef[:2]
        yy, xx = np.mgrid[0:size, 0:size]
        wx = centre[0] + (xx / (size - 1) - 0.5) * 2 * half
        wy = centre[1] + (0.5 - yy / (size - 1)) * 2 * half
        for pos, radius, colour in ((self._plate, 0.05, (235, 235, 235)), (self._cube, 0.02, (200, 30, 30)),
                                    (self._eef, 0.012, (30, 60, 220))):
            mask = (wx - pos[0]) ** 2 + (wy - pos[1]) ** 2 <= radius**2
            img[mask] = colour
        return img

    def step(self, action: np.ndarray) -> Observation:
        self._check_open()
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (ACTION_DIM,) or not np.all(np.isfinite(a)):
            raise InvalidInput(f"action must be {ACTION_DIM} finite floats", field="action")
        a = np.clip(a, -1.0, 1.0)
        self._eef = self._eef + a[:3] * _METRES_PER_UNIT
        self._eef[2] = max(self._eef[2], _TABLE_Z + 0.01)
        closing = a[6] > 0
        if closing and self._grip < 0 and np.linalg.norm(self._eef - self._cube) < _GRASP_RADIUS:
            self._held = True
        if not closing:
            if self._held:  # drop: the cube falls onto whatever is below it
                on_plate = np.linalg.norm(self._cube[:2] - self._plate[:2]) < 0.05
                self._cube[2] = _TABLE_Z + (0.03 if on_plate else 0.02)
            self._held = False
        self._grip = 1.0 if closing else -1.0
        if self._held:
            self._cube = self._eef.copy()
        self._step += 1
        if self._held_at is None and self.goal_status().success:
            self._held_at = self._step
        if self.step_cost_s > 0:
            time.sleep(self.step_cost_s)
        return self.observe()

    @property
    def goal_first_held_at(self) -> int | None:
        return self._held_at

    def _truth(self, predicate: str) -> bool:
        m = re.fullmatch(r"\(\s*(\w+)\s+([\w.]+)(?:\s+([\w.]+))?\s*\)", predicate.strip())
        if not m:
            raise InvalidInput(f"cannot parse predicate {predicate!r}", field="predicates")
        name, a, b = m.group(1).lower(), m.group(2), m.group(3)
        if a != "cube_1":
            raise InvalidInput(f"unknown object {a!r} in {predicate!r}; objects: {self.object_names()}",
                               field="predicates")
        if name == "on" and b == "plate_1":
            return bool(not self._held and np.linalg.norm(self._cube[:2] - self._plate[:2]) < 0.03
                        and self._cube[2] > _TABLE_Z + 0.025)
        if name == "lifted" and b is None:
            return bool(self._cube[2] > _TABLE_Z + 0.1)
        raise InvalidInput(f"unsupported predicate {predicate!r} in the fake scene", field="predicates")

    def evaluate(self, predicates: list[str]) -> list[PredicateStatus]:
        self._check_open()
        return [PredicateStatus(p, self._truth(p)) for p in predicates]

    def goal_status(self) -> GoalStatus:
        self._check_open()
        preds = [p for stage in self.task.stages for p in stage]
        status = self.evaluate(preds)
        done = sum(s.satisfied for s in status)
        return GoalStatus(done == len(status), done / max(len(status), 1), status,
                          stages_completed=done, n_stages=len(self.task.stages))

    def object_names(self) -> list[str]:
        return ["cube_1", "plate_1"]

    def region_positions(self) -> dict[str, np.ndarray]:
        """The kinematic table has no named regions, only its two objects."""
        self._check_open()
        return {}

    def scene_names(self) -> SceneNames:
        return SceneNames(("cube_1", "plate_1"))

    def region_names(self) -> list[str]:
        return []

    def articulation_model(self) -> dict[str, dict[str, list[float]]]:
        return {}  # nothing on the kinematic table is articulated

    def articulation_geometry(self) -> dict[str, dict[str, Any]]:
        return {}

    def table(self) -> ObjectPose | None:
        return None  # a plane with no body of its own

    def ground_truth(self) -> dict[str, Any]:
        return {"cube_1": self._cube.tolist(), "plate_1": self._plate.tolist(), "eef": self._eef.tolist(),
                "held": self._held}

    def close(self) -> None:
        self._closed = True


class FakeBackend:
    """The `fake` suite as a session backend (see tools.sessions.SessionBackend)."""

    suites = (SUITE,)

    def list_tasks(self, suite: str) -> list[TaskSpec]:
        return list_tasks()

    def get_task(self, suite: str, name_or_index: str | int) -> TaskSpec:
        return get_task(name_or_index)

    def create(self, task: TaskSpec, seed: int, init_state: int | None, perturbation: Perturbation | None,
               session_id: str) -> FakeSession:
        return FakeSession(task, seed, init_state, perturbation, session_id)
