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
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from core.errors import CorruptStore, InvalidInput, NotFound
from core.filelock import exclusive, fingerprint
from core.param_specs import (
    DEFAULT_SPECS,
    PLACEHOLDER,
    Change,
    Direction,
    MoveResult,
    ParamSpec,
    UnknownParameter,
    Value,
)
from core.paths import data_home

__all__ = ["DEFAULT_SPECS", "Change", "Direction", "MoveResult", "ParamSpec", "ParamStore", "UnknownParameter",
           "Value", "open_default_params"]

_FORMAT = "roboharness-params/1"
_PLACEHOLDER = PLACEHOLDER
# Staged values by store (resolved file path, or the in-memory store's id): what this process reads.
_STAGED: dict[str, dict[str, Value]] = {}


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

        path = data_home() / "params.json"
    return ParamStore(path)
