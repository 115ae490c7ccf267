"""What a recorder hands to ``MemoryStore.add_trajectory``: one rollout as plain data.

Policies, the scripted expert and the run-policy tool produce these; the store validates them and
writes them in one transaction. Kept free of heavy imports so any package can build them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import InvalidInput
from sim.types import ROBOT_STATE_DIM

# Context keys the statistics are grouped by; other keys are kept as free-form tags.
CONTEXT_KEYS: tuple[str, ...] = ("scene", "objects", "perturbation")
# What makes two stored trajectories the same rollout stored twice, for every backend's `memory check`
# (rows imported before content keys existed have none to compare): these columns, and the robot
# states at the first and the last node, all equal (a rerun differs at least in its wall-clock duration).
DUPLICATE_COLUMNS: tuple[str, ...] = ("policy", "instruction", "skill", "success", "context_json", "is_bridge",
                                      "n_nodes", "duration_s")


def content_key(kind: str, *parts: object) -> str:
    """The idempotency key of an imported rollout (``add_trajectory(..., key=...)``): one scheme for
    every backend and importer, e.g. ``content_key("recording", sha256)``."""
    if not kind or not parts:
        raise InvalidInput("a content key needs a kind and at least one part", field="key")
    return ":".join([kind, *(str(p) for p in parts)])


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


# ---- recordings on disk: one .npz per trajectory (no pickle), what `roboharness memory seed` reads ----

def save_recording(path: str | Path, record: TrajectoryRecord) -> Path:
    """Write one rollout as a compressed .npz: arrays for states/times/images, JSON for the rest."""
    import json

    record.validate()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with_img = [i for i, nd in enumerate(record.nodes) if nd.image is not None]
    image_index = np.full(len(record.nodes), -1, dtype=np.int32)
    image_index[with_img] = np.arange(len(with_img), dtype=np.int32)
    meta = {
        "format": "roboharness-trajectory/1",
        "policy": record.policy, "instruction": record.instruction, "skill": record.skill,
        "success": bool(record.success), "context": record.context, "is_bridge": bool(record.is_bridge),
        "duration_s": record.duration_s,
        "node_instructions": [nd.instruction for nd in record.nodes],
        "node_extra": [nd.extra for nd in record.nodes],
    }
    arrays: dict[str, np.ndarray] = {
        "meta": np.frombuffer(json.dumps(meta, default=_plain).encode(), dtype=np.uint8),
        "robot_state": np.stack([np.asarray(nd.robot_state, dtype=np.float32) for nd in record.nodes]),
        "t": np.asarray([nd.t for nd in record.nodes], dtype=np.float64),
        "image_index": image_index,
    }
    if with_img:
        arrays["images"] = np.stack([record.nodes[i].image for i in with_img])  # type: ignore[misc]
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)  # type: ignore[arg-type]
    tmp.replace(path)
    return path


def load_recording(path: str | Path) -> TrajectoryRecord:
    import json

    with np.load(Path(path), allow_pickle=False) as data:
        meta = json.loads(bytes(data["meta"]).decode())
        if meta.get("format") != "roboharness-trajectory/1":
            raise InvalidInput(f"{path}: not a roboharness trajectory recording", field="path")
        states, times, index = data["robot_state"], data["t"], data["image_index"]
        images = data["images"] if "images" in data.files else None
        nodes = [NodeRecord(meta["node_instructions"][i], states[i].astype(np.float32),
                            None if index[i] < 0 or images is None else images[index[i]],
                            float(times[i]), dict(meta["node_extra"][i])) for i in range(len(states))]
    record = TrajectoryRecord(meta["policy"], meta["instruction"], meta["skill"], nodes, bool(meta["success"]),
                              dict(meta["context"]), bool(meta["is_bridge"]), meta["duration_s"])
    record.validate()
    return record


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return str(value)
