"""A versioned JSON document: every change is a new version with its reason, evidence and a full
snapshot, so any earlier version can be restored exactly (a rollback is itself a version).

Used for the routing rules, the policy-card overlays and the TAMP domain extensions. One file,
written atomically; a file that is not ours is refused, never overwritten.
"""

from __future__ import annotations

import copy
import json
import os
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from core.errors import CorruptStore, InvalidInput


class VersionedDoc:
    def __init__(self, path: Path, kind: str, initial: dict[str, Any] | None = None):
        self.path = Path(path)
        self.kind = kind
        self._format = f"roboharness-{kind}/1"
        self._lock = threading.RLock()
        self._versions: list[dict[str, Any]] = []
        if self.path.exists():
            self._load()
        else:
            self._versions = [{"version": 0, "time": time.time(), "reason": "initial", "evidence": {},
                               "state": copy.deepcopy(initial or {})}]

    def _load(self) -> None:
        try:
            payload = json.loads(self.path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise CorruptStore(f"{self.path} is not a readable {self.kind} file ({exc}); refusing to overwrite it") from exc
        if not isinstance(payload, dict) or payload.get("format") != self._format:
            raise CorruptStore(f"{self.path} is not a {self.kind} file (format {payload.get('format')!r} "
                               f"if any); refusing to overwrite it")
        self._versions = payload["versions"]

    @property
    def state(self) -> dict[str, Any]:
        with self._lock:
            return copy.deepcopy(self._versions[-1]["state"])

    @property
    def version(self) -> int:
        return int(self._versions[-1]["version"])

    def history(self) -> list[dict[str, Any]]:
        with self._lock:
            return [{k: v for k, v in ver.items() if k != "state"} for ver in self._versions]

    def at(self, version: int) -> dict[str, Any]:
        for ver in self._versions:
            if ver["version"] == version:
                return copy.deepcopy(ver["state"])
        raise InvalidInput(f"{self.kind} has no version {version} (0…{self.version})", field="version")

    def commit(self, state: dict[str, Any], reason: str, evidence: dict[str, Any] | None = None) -> int:
        if not reason.strip():
            raise InvalidInput("every change needs a reason", field="reason")
        with self._lock:
            new = {"version": self.version + 1, "time": time.time(), "reason": reason,
                   "evidence": copy.deepcopy(evidence or {}), "state": copy.deepcopy(state)}
            self._write(self._versions + [new])
            self._versions.append(new)
            return new["version"]

    def rollback(self, version: int, reason: str) -> int:
        return self.commit(self.at(version), f"rollback to v{version}: {reason}", {"rollback_to": version})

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
