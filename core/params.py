"""The tunable parameter store: every continuous knob of the harness on a grid of bins, versioned.

Paper App. B.3 "parameter tuning": the agent never writes a value, it only says *increase*,
*decrease* or *keep*; :meth:`ParamStore.move` turns that into one step on the parameter's grid
(clamped at the edges, and it says so). Every change is a new version carrying its reason and a full
snapshot of all values, so :meth:`ParamStore.rollback` restores any earlier version exactly — and a
rollback is itself a version, so it too can be undone.

Persistence is one JSON file (``data_home()/params.json`` by default) written atomically
(temporary file + ``os.replace``); a file that is not ours is refused, never overwritten. Processes
sharing the file (eval workers) read its latest version and write under an exclusive lock, so no
change is lost. Values under validation are *staged*: this process reads them, no other one does.

Names with a ``<object>`` placeholder are templates: ``tamp.grasp_z_offset.<object>`` declares a
family, and ``tamp.grasp_z_offset.akita_black_bowl_1`` is a member that starts at the template's
default the first time it is used.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
import threading
import time
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from core.errors import CorruptStore, InvalidInput, NotFound
from core.filelock import exclusive, fingerprint

Value = float | int | str
Direction = Literal["increase", "decrease", "keep"]
_FORMAT = "roboharness-params/1"
_PLACEHOLDER = "<object>"
# Staged values by store (resolved file path, or the in-memory store's id): what this process reads.
_STAGED: dict[str, dict[str, Value]] = {}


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
          "progress estimator: pairwise-ranking linear SVM (paper), k-NN regression, or plain nearest memory state", "choice"),
    _spec("bridge.svm_c", (0.01, 0.1, 1.0, 10.0), 1.0, "C of the ranking LinearSVC"),
    _spec("bridge.table_clearance", (0.0, 0.01, 0.02, 0.03, 0.05, 0.08), 0.02,
          "minimum height of the end effector above the table surface for a feasible target (m)"),
    _spec("bridge.accept_support", (0.5, 0.75, 1.0, 1.5, 2.0), 1.0,
          "compatibility verdict: in-distribution if support distance <= this multiple of ε"),
    # Understanding checks (paper §3.1, App. B.1).
    _spec("understanding.pose_window", (3, 5, 8, 10, 15, 20, 30), 10, "observations in the pose-uncertainty window", "int"),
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
    _spec("understanding.quality.under_level", (5, 10, 15, 20, 30, 40), 20, "grey level below which a pixel is underexposed", "int"),
    _spec("understanding.quality.over_level", (215, 225, 235, 240, 245, 250), 235, "grey level above which a pixel is overexposed", "int"),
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
    # (lh01, after a failed pick nearby) no longer reads "open" — at 6 cm it did, and nothing noticed.
    _spec("understanding.scene.open_threshold", (0.02, 0.04, 0.06, 0.08, 0.1, 0.14), 0.1,
          "drawer travel (m, |joint|) beyond which a drawer is described as open"),
    # Policy hyperparameters (templates: one member per object).
    _spec("tamp.grasp_z_offset.<object>", _f(-0.03, 0.03, 13), 0.0, "TAMP grasp height offset for one object (m)"),
    _spec("tamp.grasp_x_offset.<object>", _f(-0.03, 0.03, 13), 0.0, "TAMP grasp x offset for one object (m)"),
    _spec("policy.action_scale.<object>", (0.5, 0.75, 1.0, 1.25, 1.5), 1.0,
          "multiplier on a learned policy's actions; the member name is the policy name"),
)


class ParamStore:
    """Versioned, persisted, grid-constrained parameter values. Thread-safe; one file per store."""

    def __init__(self, path: Path | None = None, specs: Iterable[ParamSpec] = DEFAULT_SPECS):
        self._lock = threading.RLock()
        self._specs: dict[str, ParamSpec] = {}
        self._templates: dict[str, ParamSpec] = {}
        self._members: dict[str, ParamSpec] = {}  # instantiated template members, by full name
        for s in specs:
            self.declare(s)
        self._path = path
        self._values: dict[str, Value] = {}
        self._history: list[Change] = []
        self._seen: tuple[int, int, int] | None = None
        self._refresh()

    def _refresh(self) -> None:
        """Reload when the file was written since we last read it (another process, another instance)."""
        if self._path is None:
            return
        seen = fingerprint(self._path)
        if seen is not None and seen != self._seen:
            self._load(self._path)
            self._seen = seen

    @contextmanager
    def _writing(self) -> Iterator[None]:
        """A read-modify-write: the thread lock, the file's lock, and the file's latest version."""
        with self._lock:
            if self._path is None:
                yield
                return
            with exclusive(self._path):
                self._refresh()
                yield

    @property
    def _key(self) -> str:
        return str(self._path.resolve()) if self._path is not None else f"memory:{id(self)}"

    def stage(self, values: dict[str, Value]) -> None:
        """Until ``unstage``, this process reads ``values`` for those names; the file is not touched."""
        for name, value in values.items():
            self.spec(name).index(value)  # on the grid, or InvalidInput
        _STAGED[self._key] = dict(values)

    def unstage(self) -> None:
        _STAGED.pop(self._key, None)

    # ---- declaration -------------------------------------------------------------------------
    def declare(self, spec: ParamSpec) -> None:
        """Add a parameter (or a ``<object>`` template). Re-declaring the same spec is a no-op."""
        with self._lock:
            table = self._templates if spec.name.endswith(_PLACEHOLDER) else self._specs
            key = spec.name[: -len(_PLACEHOLDER)] if spec.name.endswith(_PLACEHOLDER) else spec.name
            old = table.get(key)
            if old is not None and old != spec:
                raise ValueError(f"parameter {spec.name!r} is already declared differently")
            table[key] = spec

    def spec(self, name: str) -> ParamSpec:
        with self._lock:
            if name in self._specs:
                return self._specs[name]
            if name in self._members:
                return self._members[name]
            for prefix, tmpl in self._templates.items():
                suffix = name[len(prefix):]
                if name.startswith(prefix) and suffix and "." not in suffix:
                    spec = tmpl.instantiate(name)
                    self._members[name] = spec
                    return spec
            choices = list(self._specs) + [p + _PLACEHOLDER for p in self._templates]
            raise UnknownParameter(name, choices, field="name")

    def specs(self, prefix: str = "") -> list[ParamSpec]:
        with self._lock:
            out = [s for n, s in self._specs.items() if n.startswith(prefix)]
            out += [t for p, t in self._templates.items() if (p + _PLACEHOLDER).startswith(prefix)]
            return sorted(out, key=lambda s: s.name)

    # ---- reading -----------------------------------------------------------------------------
    def get(self, name: str) -> Value:
        with self._lock:
            spec = self.spec(name)
            staged = _STAGED.get(self._key, {})
            if name in staged:
                return staged[name]
            self._refresh()
            return self._values.get(name, spec.default)

    def values(self, prefix: str = "") -> dict[str, Value]:
        """Current values of all declared (non-template) parameters under ``prefix``."""
        with self._lock:
            names = [n for n in self._specs if n.startswith(prefix)]
            names += [n for n in self._values if n.startswith(prefix) and n not in self._specs]
            return {n: self.get(n) for n in sorted(set(names))}

    @property
    def version(self) -> int:
        with self._lock:
            self._refresh()
            return self._history[-1].version if self._history else 0

    def history(self, name: str | None = None) -> list[Change]:
        with self._lock:
            self._refresh()
            if name is None:
                return list(self._history)
            return [c for c in self._history if name in c.changes]

    def snapshot(self, version: int | None = None) -> dict[str, Value]:
        """The explicitly set values at ``version`` (default: now); unset parameters are at default."""
        with self._lock:
            self._refresh()
            if version is None:
                return dict(self._values)
            if version == 0:
                return {}
            for c in self._history:
                if c.version == version:
                    return dict(c.values)
            raise InvalidInput(f"no version {version}; versions are 0..{self.version}", field="version")

    # ---- changing ----------------------------------------------------------------------------
    def set(self, name: str, value: Value, reason: str) -> Change:
        """Put a parameter at a grid value (direct set, for setup and tests; the tuner uses move)."""
        spec = self.spec(name)
        value = spec.grid[spec.index(self._coerce(spec, value))]
        with self._writing():
            return self._commit({name: value}, reason, "set")

    def peek_move(self, name: str, direction: Direction) -> MoveResult:
        """What ``move`` would do, without doing it (``version`` is the current one)."""
        if direction not in ("increase", "decrease", "keep"):
            raise InvalidInput(f"direction must be increase, decrease or keep, got {direction!r}",
                               field="direction")
        with self._lock:
            spec = self.spec(name)
            old = self.get(name)
            i = spec.index(old)
            step = {"increase": 1, "decrease": -1, "keep": 0}[direction]
            j = min(max(i + step, 0), len(spec.grid) - 1)
            at_edge = step != 0 and j == i
            new = spec.grid[j]
            if j != i:
                msg = f"{name}: {old!r} -> {new!r} (bin {j + 1} of {len(spec.grid)})"
            else:
                msg = (f"{name} is already at the {'top' if step > 0 else 'bottom'} of its grid ({old!r}); unchanged"
                       if at_edge else f"{name} kept at {old!r}")
            return MoveResult(name, direction, old, new, j, len(spec.grid), at_edge, self.version, msg)

    def move(self, name: str, direction: Direction, reason: str) -> MoveResult:
        """One bin up ("increase"), down ("decrease") or none ("keep"), clamped at the grid's ends."""
        with self._writing():
            r = self.peek_move(name, direction)
            if r.new == r.old:
                return r
            return dataclasses.replace(r, version=self._commit({name: r.new}, reason, "move").version)

    def rollback(self, version: int, reason: str) -> Change:
        """Restore exactly the values of ``version`` (0 = all defaults), recorded as a new version."""
        with self._writing():
            target = self.snapshot(version)
            names = set(target) | set(self._values)
            changes = {n: (self._values.get(n), target.get(n, self.spec(n).default)) for n in sorted(names)
                       if self._values.get(n) != target.get(n)}
            return self._commit_values(target, changes, f"rollback to version {version}: {reason}", "rollback")

    # ---- internals ---------------------------------------------------------------------------
    @staticmethod
    def _coerce(spec: ParamSpec, value: Value) -> Value:
        if spec.kind == "choice" or isinstance(value, str):
            return value
        # 0.1 == 0.1000000001 on a float grid: accept the nearest grid value within 1e-9.
        for g in spec.grid:
            if abs(float(g) - float(value)) <= 1e-9:
                return g
        return value

    def _commit(self, updates: dict[str, Value], reason: str, kind: str) -> Change:
        if not isinstance(reason, str) or not reason.strip():
            raise InvalidInput("every parameter change needs a reason", field="reason")
        new_values = dict(self._values)
        changes: dict[str, tuple[Value | None, Value]] = {}
        for n, v in updates.items():
            changes[n] = (self.get(n), v)
            new_values[n] = v
        return self._commit_values(new_values, changes, reason, kind)

    def _commit_values(self, values: dict[str, Value], changes: dict[str, tuple[Value | None, Value]],
                       reason: str, kind: str) -> Change:
        change = Change(self.version + 1, time.time(), reason.strip(), changes, dict(values), kind)
        history = [*self._history, change]
        if self._path is not None:
            self._write(self._path, values, history)
            self._seen = fingerprint(self._path)
        self._values = dict(values)
        self._history = history
        return change

    def _load(self, path: Path) -> None:
        try:
            data = json.loads(path.read_text())
            if data.get("format") != _FORMAT:
                raise ValueError(f"format {data.get('format')!r}")
            values = dict(data["values"])
            history = [Change.from_dict(d) for d in data["history"]]
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise CorruptStore(f"{path} is not a RoboHarness parameter file ({exc}); refusing to use or "
                               "overwrite it") from None
        # A parameter no longer declared, or a value no longer on its grid, falls back to its default.
        self._values = {n: v for n, v in values.items() if self._known(n) and v in self.spec(n).grid}
        self._history = history

    def _known(self, name: str) -> bool:
        try:
            self.spec(name)
            return True
        except NotFound:
            return False

    @staticmethod
    def _write(path: Path, values: dict[str, Value], history: list[Change]) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        payload = {"format": _FORMAT, "values": values, "history": [c.to_dict() for c in history]}
        fd, tmp = tempfile.mkstemp(prefix=".params-", suffix=".json", dir=path.parent)
        try:
            with os.fdopen(fd, "w") as fh:
                json.dump(payload, fh, indent=1, sort_keys=True)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


def open_default_params(path: Path | None = None) -> ParamStore:
    """The store the server uses (``ToolContext.service('params')``): ``data_home()/params.json``."""
    if path is None:
        from core.paths import data_home

        path = data_home() / "params.json"
    return ParamStore(path)
