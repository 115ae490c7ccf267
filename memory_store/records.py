"""What a recorder hands to ``MemoryStore.add_trajectory``: one rollout as plain data.

Policies, the scripted expert and the run-policy tool produce these; the store validates them and
writes them in one transaction. Kept free of heavy imports so any package can build them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from core.errors import InvalidInput
from sim.types import ROBOT_STATE_DIM

# Context keys the statistics are grouped by; other keys are kept as free-form tags.
CONTEXT_KEYS: tuple[str, ...] = ("scene", "objects", "perturbation")


@dataclass
class NodeRecord:
    """One step of a rollout: the active subtask instruction, the robot state and (optionally) an image.

    ``t`` is seconds since the start of the rollout. ``extra`` is free JSON-serialisable data
    (e.g. the action, the step index in the simulator, a progress value).
    """

    instruction: str
    robot_state: np.ndarray  # (ROBOT_STATE_DIM,) float, layout in sim.types.ROBOT_STATE_LAYOUT
    image: np.ndarray | None = None  # HxWx3 uint8, or None when the step was not rendered
    t: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    def validate(self, index: int) -> None:
        where = f"nodes[{index}]"
        if not isinstance(self.instruction, str) or not self.instruction.strip():
            raise InvalidInput(f"{where}.instruction must be a non-empty string", field=f"{where}.instruction")
        state = np.asarray(self.robot_state)
        if state.shape != (ROBOT_STATE_DIM,) or not np.all(np.isfinite(state)):
            raise InvalidInput(
                f"{where}.robot_state must be {ROBOT_STATE_DIM} finite floats, got shape {state.shape}",
                field=f"{where}.robot_state",
            )
        if self.image is not None:
            img = np.asarray(self.image)
            if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
                raise InvalidInput(
                    f"{where}.image must be an HxWx3 uint8 array, got {img.shape} {img.dtype}",
                    field=f"{where}.image",
                )


@dataclass
class TrajectoryRecord:
    """One rollout of one policy: ordered nodes, the outcome from the simulator's goal check, context.

    ``skill`` is the task type (e.g. "pick_place", "open_drawer"); ``context`` may carry "scene",
    "objects" (a list or a string), "perturbation" (a category name or "none") and any other tags.
    ``is_bridge`` marks a Memory Bridge handoff trajectory.
    """

    policy: str
    instruction: str
    skill: str
    nodes: list[NodeRecord]
    success: bool
    context: dict[str, Any] = field(default_factory=dict)
    is_bridge: bool = False
    duration_s: float | None = None

    def validate(self) -> None:
        for name in ("policy", "instruction", "skill"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.strip():
                raise InvalidInput(f"{name} must be a non-empty string", field=name)
        if not self.nodes:
            raise InvalidInput("a trajectory needs at least one node", field="nodes")
        for i, node in enumerate(self.nodes):
            node.validate(i)
        if self.duration_s is not None and not (self.duration_s >= 0):
            raise InvalidInput("duration_s must be >= 0", field="duration_s")

    def context_key(self) -> dict[str, str]:
        """The (scene, objects, perturbation) triple the statistics are grouped by, as strings."""
        out: dict[str, str] = {}
        for key in CONTEXT_KEYS:
            value = self.context.get(key)
            if value is None or value == "" or value == []:
                out[key] = "none" if key == "perturbation" else "*"
            elif isinstance(value, list | tuple | set):
                out[key] = ",".join(sorted(str(v) for v in value))
            else:
                out[key] = str(value)
        return out
