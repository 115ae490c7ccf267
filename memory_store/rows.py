"""The rows the memory store returns: nodes, trajectories, node windows (plain frozen dataclasses)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.errors import NotFound


class UnknownNode(NotFound):
    kind = "node"


class UnknownTrajectory(NotFound):
    kind = "trajectory"


@dataclass(frozen=True)
class Node:
    id: int
    trajectory_id: int
    step_index: int
    instruction: str
    t: float
    robot_state: np.ndarray
    has_image: bool
    prev_id: int | None
    next_id: int | None
    extra: dict[str, Any]
    policy: str
    success: bool

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "trajectory_id": self.trajectory_id, "step_index": self.step_index,
                "instruction": self.instruction, "t": self.t,
                "robot_state": [float(v) for v in self.robot_state], "has_image": self.has_image,
                "prev_id": self.prev_id, "next_id": self.next_id, "extra": self.extra,
                "policy": self.policy, "success": self.success}


@dataclass(frozen=True)
class Trajectory:
    id: int
    policy: str
    instruction: str
    skill: str
    success: bool
    context: dict[str, Any]
    is_bridge: bool
    duration_s: float | None
    n_nodes: int
    created_at: float
    first_node_id: int

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class NodeWindow:
    node: Node
    neighbours: list[Node]  # the nodes step_index - l … step_index + l of the same trajectory, in order


_NODE_SQL = """SELECT n.id, n.trajectory_id, n.step_index, i.text, n.t, n.robot_state,
                      (n.image_png IS NOT NULL OR n.image_path IS NOT NULL), n.prev_id, n.next_id,
                      n.extra_json, t.policy, t.success
               FROM nodes n JOIN instructions i ON i.id = n.instruction_id
                            JOIN trajectories t ON t.id = n.trajectory_id"""


def _node(row: Sequence[Any]) -> Node:
    return Node(int(row[0]), int(row[1]), int(row[2]), row[3], float(row[4]),
                np.frombuffer(row[5], dtype=np.float32).copy(), bool(row[6]), row[7], row[8],
                json.loads(row[9]), row[10], bool(row[11]))
