"""The agent's only way to the harness: an MCP client session, with every call recorded in a trace.

``connect()`` opens an in-process session (no socket), a stdio session (spawns ``roboharness serve
--stdio``) or a streamable-HTTP session. ``HarnessClient.call`` returns the tool's structured
content, or raises :class:`ToolCallError` carrying the server's error envelope (code, message, field).
Both are checked against the tool's schemas from tools/list (agent/seam.py): a result or envelope they do
not allow raises :class:`~agent.seam.ResultSchemaError` instead.
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from jsonschema.exceptions import ValidationError

from agent.seam import ResultSchemaError, Seam

ERROR_META_KEY = "roboharness/error"  # where the server puts its error envelope (code, message, field)


class ToolCallError(RuntimeError):
    def __init__(self, tool: str, envelope: dict[str, Any]):
        self.tool = tool
        self.code = str(envelope.get("code", ""))  # one of the error schema's enum (checked before raising)
        self.field = envelope.get("field")
        self.envelope = envelope
        super().__init__(f"{tool}: [{self.code}] {envelope.get('message', envelope)}")


@dataclass
class TraceEntry:
    index: int
    tool: str
    arguments: dict[str, Any]
    result: dict[str, Any] | None
    error: dict[str, Any] | None
    seconds: float
    note: str = ""  # why the agent made the call (routing reasons etc.)

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "tool": self.tool, "arguments": self.arguments, "result": self.result,
                "error": self.error, "seconds": round(self.seconds, 4), "note": self.note}


@dataclass
class Trace:
    seed: int
    meta: dict[str, Any] = field(default_factory=dict)
    entries: list[TraceEntry] = field(default_factory=list)
    decisions: list[dict[str, Any]] = field(default_factory=list)

    def save(self, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        payload = {"seed": self.seed, "meta": self.meta, "decisions": self.decisions,
                   "calls": [e.to_dict() for e in self.entries]}
        path.write_text(json.dumps(payload, indent=1, default=_jsonable))
        return path

    @staticmethod
    def load(path: Path) -> dict[str, Any]:
        loaded: dict[str, Any] = json.loads(Path(path).read_text())
        return loaded


def _jsonable(v: Any) -> Any:
    try:
        import numpy as np

        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, np.generic):
            return v.item()
    except ImportError:  # pragma: no cover
        pass
    return str(v)


def _content_text(result: Any) -> str:
    parts = []
    for c in getattr(result, "content", []) or []:
        text = getattr(c, "text", None)
        if text:
            parts.append(text)
    return "\n".join(parts)


class HarnessClient:
    """Wraps an entered ``mcp.Client``; records every call into ``trace``."""

    def __init__(self, client: Any, trace: Trace, on_progress: Callable[[str, float, float | None, str | None], None]
                 | None = None):
        self._client = client
        self.trace = trace
        self._on_progress = on_progress
        self._seam: Seam | None = None

    async def seam(self) -> Seam:
        """The tools' schemas, read from tools/list once per session."""
        if self._seam is None:
            self._seam = Seam((await self._client.list_tools()).tools)
        return self._seam

    def _record(self, tool: str, arguments: dict[str, Any], result: dict[str, Any] | None,
                error: dict[str, Any] | None, seconds: float, note: str) -> None:
        entry = TraceEntry(len(self.trace.entries), tool, arguments, result, error, seconds, note)
        self.trace.entries.append(entry)

    async def call(self, tool: str, arguments: dict[str, Any] | None = None, *, note: str = "",
                   timeout_s: float | None = 900.0) -> dict[str, Any]:
        arguments = dict(arguments or {})
        seam = await self.seam()
        t0 = time.perf_counter()

        async def progress(done: float, total: float | None, message: str | None) -> None:
            if self._on_progress is not None:
                self._on_progress(tool, done, total, message)

        try:
            result = await self._client.call_tool(tool, arguments, read_timeout_seconds=timeout_s,
                                                  progress_callback=progress)
        except RuntimeError as exc:
            # the MCP SDK checks structured content against the same listed schema before we see it
            if not isinstance(exc.__cause__, ValidationError):
                raise
            violation = ResultSchemaError.from_validation(tool, exc.__cause__)
            self._record(tool, arguments, None, violation.to_dict(), time.perf_counter() - t0, note)
            raise violation from exc
        dt = time.perf_counter() - t0
        structured = getattr(result, "structured_content", None)
        if getattr(result, "is_error", False):
            meta = getattr(result, "meta", None) or {}
            envelope = meta.get(ERROR_META_KEY) if isinstance(meta, dict) else None
            if envelope is None and isinstance(structured, dict) and structured:
                envelope = structured
            if envelope is None:
                text = _content_text(result)
                try:
                    envelope = json.loads(text)
                except (json.JSONDecodeError, TypeError):
                    envelope = {"message": text}  # no envelope: the error schema check below says so
            envelope = envelope.get("error", envelope) if isinstance(envelope, dict) else {"message": str(envelope)}
            self._record(tool, arguments, None, envelope, dt, note)
            seam.check_error(tool, envelope)
            raise ToolCallError(tool, envelope)
        if structured is None:
            text = _content_text(result)
            try:
                structured = json.loads(text)
            except (json.JSONDecodeError, TypeError):
                structured = {"text": text}
        self._record(tool, arguments, structured, None, dt, note)
        seam.check(tool, structured)
        return structured

    async def read_resource(self, uri: str) -> list[Any]:
        result = await self._client.read_resource(uri)
        return list(result.contents)

    async def list_tools(self) -> list[str]:
        return (await self.seam()).names


@contextlib.asynccontextmanager
async def connect(transport: str = "memory", *, url: str | None = None, env: dict[str, str] | None = None,
                  server: Any = None) -> AsyncIterator[Any]:
    """An entered ``mcp.Client``: 'memory' (in-process), 'stdio' (spawned server) or 'http' (url)."""
    from mcp import Client

    if transport == "memory":
        if server is None:  # the agent imports nothing of the server: its caller builds one and hands it in
            raise ValueError("transport 'memory' needs server= (an MCP server object to connect to in-process)")
        target: Any = server
    elif transport == "stdio":
        import os

        from mcp import StdioServerParameters

        target = StdioServerParameters(command=sys.executable, args=["-m", "cli.main", "serve", "--stdio"],
                                       env={**os.environ, **(env or {})})
    elif transport == "http":
        if not url:
            raise ValueError("transport 'http' needs url= (e.g. http://127.0.0.1:8765/mcp)")
        target = url
    else:
        raise ValueError(f"unknown transport {transport!r}: memory, stdio or http")
    async with Client(target) as client:
        yield client
