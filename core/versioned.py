"""A versioned JSON document: every change is a new version with its reason, evidence and a full
snapshot, so any earlier version can be restored exactly (a rollback is itself a version).

Used for the routing rules, the evolution log and the TAMP domain extensions. One file, written
atomically; a file that is not ours is refused, never overwritten.

Several processes may share the file (eval workers on one ROBOHARNESS_HOME): every read sees the
file's latest version, and every write is a read-modify-write under an exclusive lock (``update``), so
no process's change is lost to another's stale copy. A change under validation can be *staged*: it is
what this process reads until it is committed or dropped, and other processes never see it.
"""

from __future__ import annotations

import copy
import json
import os
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from core.errors import CorruptStore, InvalidInput
from core.filelock import exclusive, fingerprint

State = dict[str, Any]
# Staged changes by resolved file path: f(committed state) -> the state this process reads.
_STAGED: dict[str, Callable[[State], State]] = {}


class VersionedDoc:
    def __init__(self, path: Path, kind: str, initial: dict[str, Any] | None = None):
        self.path = Path(path)
        self.kind = kind
        self._format = f"roboharness-{kind}/1"
        self._lock = threading.RLock()
        self._versions: list[dict[str, Any]] = [{"version": 0, "time": time.time(), "reason": "initial",
                                                  "evidence": {}, "state": copy.deepcopy(initial or {})}]
        self._seen: tuple[int, int, int] | None = None
        self._refresh()

    def _refresh(self) -> None:
        """Reload when another process (or another instance) has written the file since we last read it."""
        seen = fingerprint(self.path)
        if seen is not None and seen != self._seen:
            self._load()
            self._seen = seen

    def _load(self) -> None:
        try:
            payload = json.loads(self.path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise CorruptStore(
                f"{self.path} is not a readable {self.kind} file ({exc}); refusing to overwrite it"
            ) from exc
        if not isinstance(payload, dict) or payload.get("format") != self._format:
            raise CorruptStore(f"{self.path} is not a {self.kind} file (format {payload.get('format')!r} "
                               f"if any); refusing to overwrite it")
        self._versions = payload["versions"]

    @property
    def _key(self) -> str:
        return str(self.path.resolve())

    @property
    def state(self) -> State:
        """The latest committed state, with this process's staged change applied if there is one."""
        staged = _STAGED.get(self._key)
        committed = self.committed_state
        return staged(committed) if staged is not None else committed

    @property
    def committed_state(self) -> State:
        with self._lock:
            self._refresh()
            return copy.deepcopy(self._versions[-1]["state"])

    @property
    def version(self) -> int:
        with self._lock:
            self._refresh()
            return int(self._versions[-1]["version"])

    def history(self) -> list[dict[str, Any]]:
        with self._lock:
            self._refresh()
            return [{k: v for k, v in ver.items() if k != "state"} for ver in self._versions]

    def at(self, version: int) -> State:
        with self._lock:
            self._refresh()
            versions = list(self._versions)
        for ver in versions:
            if ver["version"] == version:
                return copy.deepcopy(ver["state"])
        raise InvalidInput(f"{self.kind} has no version {version} (0…{self.version})", field="version")

    def commit(self, state: State, reason: str, evidence: dict[str, Any] | None = None) -> int:
        """Make ``state`` the new version (whatever other processes committed meanwhile is replaced:
        prefer ``update`` for changes that build on the current state)."""
        return self.update(lambda _: state, reason, evidence)

    def update(self, change: Callable[[State], State], reason: str, evidence: dict[str, Any] | None = None) -> int:
        """Commit ``change(latest committed state)`` as one locked read-modify-write; returns the new version."""
        if not reason.strip():
            raise InvalidInput("every change needs a reason", field="reason")
        with self._lock, exclusive(self.path):
            self._refresh()
            new: dict[str, Any] = {
                "version": int(self._versions[-1]["version"]) + 1, "time": time.time(), "reason": reason,
                "evidence": copy.deepcopy(evidence or {}),
                "state": copy.deepcopy(change(copy.deepcopy(self._versions[-1]["state"])))}
            self._write(self._versions + [new])
            self._versions.append(new)
            self._seen = fingerprint(self.path)
            return int(new["version"])

    def rollback(self, version: int, reason: str) -> int:
        return self.commit(self.at(version), f"rollback to v{version}: {reason}", {"rollback_to": version})

    # ----- staging: a change this process tries before anyone else sees it ------------------------
    def stage(self, change: Callable[[State], State]) -> None:
        """Until ``unstage``, this process reads ``change(committed state)``; the file is not touched."""
        _STAGED[self._key] = change

    def unstage(self) -> None:
        _STAGED.pop(self._key, None)

    def _write(self, versions: list[dict[str, Any]]) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.")
        try:
            with os.fdopen(fd, "w") as f:
                json.dump({"format": self._format, "versions": versions}, f, indent=1, default=str)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
