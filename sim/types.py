"""Plain data types of the simulation layer (no heavy imports). The narrow port other packages use."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

# Robot state vector layout (d_s = 16): 7 joint positions, end-effector (grip site) position (3),
# end-effector quaternion (4, x y z w, of the grip site frame), 2 gripper finger positions.
ROBOT_STATE_DIM = 16
ROBOT_STATE_LAYOUT = {"joint_pos": (0, 7), "eef_pos": (7, 10), "eef_quat": (10, 14), "gripper": (14, 16)}

PerturbationCategory = Literal[
    "robot_init", "language", "layout", "background", "lighting", "camera", "sensor_noise"
]
PERTURBATION_CATEGORIES: tuple[str, ...] = (
    "robot_init", "language", "layout", "background", "lighting", "camera", "sensor_noise",
)
CAMERAS: tuple[str, ...] = ("agentview", "wrist")


@dataclass(frozen=True)
class Perturbation:
    category: str
    severity: float  # 0 = none … 1 = strongest

    def to_dict(self) -> dict[str, Any]:
        return {"category": self.category, "severity": self.severity}


@dataclass(frozen=True)
class TaskSpec:
    """A task of a suite: a BDDL problem plus its natural-language instruction."""

    suite: str
    name: str
    instruction: str
    bddl_path: str
    index: int = 0
    # For tasks written as ordered stages: each stage is a list of goal predicate strings.
    stages: tuple[tuple[str, ...], ...] = ()
    # How the task file approximates its sentence (which instance is which, how a goal is checked): for
    # people reading the suite (README, BDDL comments). Never returned by a tool: it answers the task.
    notes: str = ""

    def to_dict(self) -> dict[str, Any]:
        """What an agent may know of a task: its suite, name, position and instruction."""
        return {"suite": self.suite, "name": self.name, "instruction": self.instruction, "index": self.index}


@dataclass
class ObjectPose:
    name: str
    position: np.ndarray  # (3,) metres, in the robot-base frame of sim/frame.py (the world frame in kitchen scenes)
    quaternion: np.ndarray  # (4,) x y z w
    # (2, 3): lowest and highest corner of the object's box relative to its origin, in its upright frame
    # (world z up, x along its perceived heading; sim/perception.py). None where perception gives no shape.
    box: np.ndarray | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "position": [float(v) for v in self.position],
                               "quaternion": [float(v) for v in self.quaternion]}
        if self.box is not None:
            out["box"] = [[round(float(v), 4) for v in corner] for corner in self.box]
        return out


@dataclass
class Observation:
    step: int
    robot_state: np.ndarray  # (ROBOT_STATE_DIM,)
    # estimated object poses (with the session's pose noise): a dict, or sim.perception.PerceivedScene
    perception: Mapping[str, ObjectPose]
    images: dict[str, np.ndarray] = field(default_factory=dict)  # camera -> HxWx3 uint8, only on demand
    # Articulated-object state as a perception system would report it (joint name -> value).
    articulation: dict[str, float] = field(default_factory=dict)


@dataclass
class PredicateStatus:
    predicate: str  # e.g. "(In akita_black_bowl_1 wooden_cabinet_1_top_region)"
    satisfied: bool


@dataclass
class GoalStatus:
    success: bool
    progress: float
    predicates: list[PredicateStatus]
    stages_completed: int = 0
    n_stages: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "success": self.success,
            "progress": self.progress,
            "predicates": [{"predicate": p.predicate, "satisfied": p.satisfied} for p in self.predicates],
            "stages_completed": self.stages_completed,
            "n_stages": self.n_stages,
        }


@dataclass(frozen=True)
class SceneNames:
    """What each name of a scene is, as a scene graph would say it: the movable objects, the fixtures,
    the named regions (each with the object or fixture it belongs to) and which objects or fixtures are
    articulated (a drawer's cabinet, a door, a knob). What a subtask may name (sim.subtasks)."""

    objects: tuple[str, ...]
    fixtures: tuple[str, ...] = ()
    regions: dict[str, str | None] = field(default_factory=dict)
    articulated: frozenset[str] = frozenset()

    def kind(self, name: str) -> str | None:
        """"object", "fixture", "region", or None for a name not in the scene."""
        for kind, names in (("object", self.objects), ("fixture", self.fixtures), ("region", self.regions)):
            if name in names:
                return kind
        return None

    def all(self) -> list[str]:
        return [*self.objects, *self.fixtures, *self.regions]
