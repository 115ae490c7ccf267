"""What can be tuned: each parameter's grid of admissible values, default and meaning
(:data:`DEFAULT_SPECS`), and the records of the store in core.params (a version, a move's result).

Names with a ``<object>`` placeholder are templates (``tamp.grasp_z_offset.<object>``): each object
gets its own member, starting at the template's default.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from core.errors import InvalidInput, NotFound

Value = float | int | str
Direction = Literal["increase", "decrease", "keep"]
PLACEHOLDER = "<object>"


class UnknownParameter(NotFound):
    kind = "parameter"


@dataclass(frozen=True)
class ParamSpec:
    """One tunable parameter: its grid of admissible values (ordered), default and meaning."""

    name: str
    grid: tuple[Value, ...]
    default: Value
    description: str
    kind: Literal["float", "int", "choice"] = "float"

    def __post_init__(self) -> None:
        if not self.grid:
            raise ValueError(f"parameter {self.name!r} needs a non-empty grid")
        if len(set(self.grid)) != len(self.grid):
            raise ValueError(f"parameter {self.name!r}: grid values must be distinct")
        if self.kind != "choice" and list(self.grid) != sorted(self.grid):  # type: ignore[type-var]
            raise ValueError(f"parameter {self.name!r}: a numeric grid must be ascending")
        if self.default not in self.grid:
            raise ValueError(f"parameter {self.name!r}: default {self.default!r} is not on its grid")

    def index(self, value: Value) -> int:
        try:
            return self.grid.index(value)
        except ValueError:
            raise InvalidInput(
                f"{value!r} is not on the grid of {self.name!r}: {list(self.grid)}", field="value"
            ) from None

    def instantiate(self, name: str) -> ParamSpec:
        return ParamSpec(name, self.grid, self.default, self.description, self.kind)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "grid": list(self.grid), "default": self.default,
                "description": self.description, "kind": self.kind}


@dataclass(frozen=True)
class Change:
    """One version of the store: what changed, why, and the full values after the change."""

    version: int
    at: float
    reason: str
    changes: dict[str, tuple[Value | None, Value]]  # name -> (old, new)
    values: dict[str, Value]
    kind: str = "set"  # "set" | "move" | "rollback"

    def to_dict(self) -> dict[str, Any]:
        return {"version": self.version, "at": self.at, "reason": self.reason, "kind": self.kind,
                "changes": {k: list(v) for k, v in self.changes.items()}, "values": dict(self.values)}

    @staticmethod
    def from_dict(d: dict[str, Any]) -> Change:
        return Change(int(d["version"]), float(d["at"]), str(d["reason"]),
                      {k: (v[0], v[1]) for k, v in d["changes"].items()}, dict(d["values"]),
                      str(d.get("kind", "set")))


@dataclass(frozen=True)
class MoveResult:
    name: str
    direction: Direction
    old: Value
    new: Value
    index: int
    n_bins: int
    at_edge: bool  # the move was asked to go past the end of the grid and stayed put
    version: int
    message: str


def _f(lo: float, hi: float, n: int) -> tuple[float, ...]:
    step = (hi - lo) / (n - 1)
    return tuple(round(lo + i * step, 6) for i in range(n))


def _spec(name: str, grid: Sequence[Value], default: Value, description: str,
          kind: Literal["float", "int", "choice"] = "float") -> ParamSpec:
    return ParamSpec(name, tuple(grid), default, description, kind)


# The declared parameters. Grids are coarse on purpose: the tuner moves one bin at a time.
DEFAULT_SPECS: tuple[ParamSpec, ...] = (
    # Memory retrieval for the bridge (paper §3.2.1).
    _spec("bridge.k_text", (8, 16, 32, 64, 128, 256), 64, "K_text: nodes kept by the text stage of retrieval", "int"),
    _spec("bridge.k_vis", (2, 4, 6, 8, 12, 16, 24, 32), 8, "K_vis: anchor nodes kept by the visual stage", "int"),
    # Memory Bridge (paper §3.2.2).
    _spec("bridge.l", (1, 2, 3, 4, 5, 6, 8, 10, 15, 20), 6, "l: nodes expanded before and after each anchor", "int"),
    _spec("bridge.dt", (0.025, 0.05, 0.1, 0.2, 0.5, 1.0), 0.05, "Δt: seconds between adjacent nodes (score unit)"),
    _spec("bridge.epsilon", (0.02, 0.04, 0.06, 0.08, 0.1, 0.15, 0.2, 0.3, 0.5), 0.15,
          "ε: support radius (L2 in robot-state units) of R_conf around the expanded memory states"),
    _spec("bridge.lambda_motion", (0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0), 0.5,
          "λ_motion: weight of motion cost against progress score in target selection"),
    _spec("bridge.n_candidates", (64, 128, 256, 512, 1024, 2048), 512, "candidate states sampled per bridge", "int"),
    _spec("bridge.sample_scale", (0.1, 0.25, 0.5, 0.75, 1.0), 0.5,
          "candidate sampling noise as a fraction of ε (around expanded memory states)"),
    _spec("bridge.estimator", ("rank_svm", "knn", "nearest"), "rank_svm",
          "progress estimator: pairwise-ranking linear SVM (paper), k-NN regression, or plain nearest memory state",
          "choice"),
    _spec("bridge.svm_c", (0.01, 0.1, 1.0, 10.0), 1.0, "C of the ranking LinearSVC"),
    _spec("bridge.table_clearance", (0.0, 0.01, 0.02, 0.03, 0.05, 0.08), 0.02,
          "minimum height of the end effector above the table surface for a feasible target (m)"),
    _spec("bridge.accept_support", (0.5, 0.75, 1.0, 1.5, 2.0), 1.0,
          "compatibility verdict: in-distribution if support distance <= this multiple of ε"),
    # Understanding checks (paper §3.1, App. B.1).
    _spec("understanding.pose_window", (3, 5, 8, 10, 15, 20, 30), 10, "observations in the pose-uncertainty window",
          "int"),
    _spec("understanding.pose_std_threshold", (0.002, 0.005, 0.01, 0.02, 0.03, 0.05), 0.01,
          "pose uncertainty: max position std (m) of an object for a 'stable' verdict"),
    _spec("understanding.visual_threshold", _f(0.3, 0.95, 14), 0.9,
          "visual context: min cosine similarity to a policy's memory for an 'in-distribution' verdict"),
    _spec("understanding.semantic_threshold", _f(0.2, 0.9, 15), 0.5,
          "semantic context: min cosine similarity to a policy's language for a 'match' verdict"),
    _spec("understanding.quality_threshold", _f(0.2, 0.9, 15), 0.7, "input quality: min combined score for 'usable'"),
    _spec("understanding.quality.w_exposure", _f(0.0, 1.0, 11), 0.3, "weight of exposure in the quality score"),
    _spec("understanding.quality.w_sharpness", _f(0.0, 1.0, 11), 0.2, "weight of sharpness in the quality score"),
    _spec("understanding.quality.w_contrast", _f(0.0, 1.0, 11), 0.1, "weight of contrast in the quality score"),
    _spec("understanding.quality.w_entropy", _f(0.0, 1.0, 11), 0.1, "weight of entropy in the quality score"),
    _spec("understanding.quality.w_noise", _f(0.0, 1.0, 11), 0.3, "weight of (low) sensor noise in the quality score"),
    _spec("understanding.quality.noise_ref", (2.0, 4.0, 6.0, 8.0, 12.0, 16.0), 8.0,
          "estimated noise σ (grey levels) at which the noise component reaches 0"),
    _spec("understanding.quality.under_level", (5, 10, 15, 20, 30, 40), 20,
          "grey level below which a pixel is underexposed", "int"),
    _spec("understanding.quality.over_level", (215, 225, 235, 240, 245, 250), 235,
          "grey level above which a pixel is overexposed", "int"),
    _spec("understanding.quality.sharpness_ref", (10.0, 25.0, 50.0, 100.0, 200.0, 400.0), 100.0,
          "Laplacian variance that counts as fully sharp"),
    _spec("understanding.quality.w_reference", _f(0.0, 1.0, 11), 0.5,
          "weight of consistency with the camera's nominal frames in memory (exposure, colour, contrast shift)"),
    _spec("understanding.quality.reference_tolerance", (1.5, 2.0, 3.0, 4.0, 6.0, 8.0), 3.0,
          "z of the largest photometric shift at which the reference component falls to exp(-1/2)"),
    _spec("understanding.quality.reference_floor", (0.005, 0.01, 0.02, 0.03, 0.05), 0.01,
          "least spread (log units) credited to a reference feature, so rendering jitter is no alarm"),
    _spec("understanding.quality.reference_frames", (16, 32, 64, 128, 256), 64,
          "most nominal memory frames of the scene used as the camera's photometric reference", "int"),
    _spec("understanding.visual.w_layout", _f(0.0, 1.0, 11), 0.5,
          "visual context: weight of the layout (edge-orientation grid) cosine against the scene-CNN cosine"),
    _spec("understanding.visual.layout_candidates", (16, 32, 64, 128, 256, 512), 64,
          "visual context: per policy, memory nodes nearest by scene-CNN cosine that are compared on layout", "int"),
    _spec("understanding.scene.middle_tolerance", (0.01, 0.02, 0.03, 0.05, 0.08), 0.03,
          "m: objects closer than this along an axis are not 'left/right of' each other"),
    # LIBERO's drawer model calls a cabinet drawer open past 14 cm of travel and samples "open" drawers at
    # 14-16 cm; 10 cm keeps a margin below those (perception noise) while a drawer pushed back to 9.6 cm
    # (lh01, after a failed pick nearby) does not read "open", as it would at 6 cm.
    _spec("understanding.scene.open_threshold", (0.02, 0.04, 0.06, 0.08, 0.1, 0.14), 0.1,
          "drawer travel (m, |joint|) beyond which a drawer is described as open"),
    # Policy hyperparameters (templates: one member per object).
    _spec("tamp.grasp_z_offset.<object>", _f(-0.03, 0.03, 13), 0.0, "TAMP grasp height offset for one object (m)"),
    _spec("tamp.grasp_x_offset.<object>", _f(-0.03, 0.03, 13), 0.0, "TAMP grasp x offset for one object (m)"),
    _spec("policy.action_scale.<object>", (0.5, 0.75, 1.0, 1.25, 1.5), 1.0,
          "multiplier on a learned policy's actions; the member name is the policy name"),
)
