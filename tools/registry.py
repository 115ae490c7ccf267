"""One registry of tools. A tool is a record: name, group, description for the agent, input and
result models (their JSON schemas are the MCP input/output schemas and the OpenAPI bodies), a
handler and MCP annotations. Transports (server/) are thin loops over this registry.

Tool modules declare ``TOOLS: list[Tool]`` built with :func:`tool`; ``tools.catalog`` lists the modules.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from core.errors import InvalidInput, UnknownTool

GROUPS = ("session", "policies", "understanding", "memory", "bridge", "evolution", "safety")


@dataclass(frozen=True)
class Tool:
    name: str
    group: str
    description: str
    input_model: type[BaseModel]
    result_model: type[BaseModel]
    handler: Callable[[Any, Any], BaseModel]  # (input, ToolContext) -> result; sync, run in a worker thread
    read_only: bool = False
    destructive: bool = False
    idempotent: bool = False
    long_running: bool = False  # reports progress and honours cancellation
    title: str | None = None
    # Optional non-blocking attempt from caches: (input, ToolContext) -> result, or None when the answer
    # is not at hand. Transports call it on their event loop and fall back to ``handler`` in a worker
    # thread on None. It must never do I/O beyond a stat, nor take a lock another thread may hold long.
    # Why: for a cached read (a policy card) the thread hop costs more than the work itself.
    fast: Callable[[Any, Any], BaseModel | None] | None = None

    def input_schema(self) -> dict[str, Any]:
        return self.input_model.model_json_schema()

    def output_schema(self) -> dict[str, Any]:
        return self.result_model.model_json_schema()

    def annotations(self) -> dict[str, Any]:
        return {
            "title": self.title or self.name.replace("_", " "),
            "readOnlyHint": self.read_only,
            "destructiveHint": self.destructive,
            "idempotentHint": self.idempotent,
            "openWorldHint": False,
        }


def tool(
    name: str,
    group: str,
    input_model: type[BaseModel],
    result_model: type[BaseModel],
    *,
    read_only: bool = False,
    destructive: bool = False,
    idempotent: bool = False,
    long_running: bool = False,
    title: str | None = None,
    fast: Callable[[Any, Any], BaseModel | None] | None = None,
) -> Callable[[Callable[[Any, Any], BaseModel]], Tool]:
    """Decorator: turns a handler into a Tool. The handler's docstring is the description the agent reads."""

    def wrap(handler: Callable[[Any, Any], BaseModel]) -> Tool:
        doc = (handler.__doc__ or "").strip()
        if not doc:
            raise ValueError(f"tool {name!r} needs a docstring: it is the description an agent reads")
        if group not in GROUPS:
            raise ValueError(f"tool {name!r}: unknown group {group!r}; one of {GROUPS}")
        import inspect

        if fast is not None and (long_running or not read_only):
            raise ValueError(f"tool {name!r}: only a read-only, short tool may have a fast path")
        return Tool(name, group, inspect.cleandoc(doc), input_model, result_model, handler,
                    read_only, destructive, idempotent, long_running, title, fast)

    return wrap


class ToolRegistry:
    def __init__(self, tools: Iterable[Tool] = ()):
        self._tools: dict[str, Tool] = {}
        for t in tools:
            self.add(t)

    def add(self, t: Tool) -> None:
        if t.name in self._tools:
            raise ValueError(f"duplicate tool name {t.name!r}")
        self._tools[t.name] = t

    def get(self, name: str) -> Tool:
        try:
            return self._tools[name]
        except KeyError:
            raise UnknownTool(name, self._tools, field="name") from None

    def __iter__(self):
        return iter(self._tools.values())

    def __len__(self) -> int:
        return len(self._tools)

    def names(self) -> list[str]:
        return list(self._tools)

    def validate(self, name: str, arguments: dict[str, Any] | None) -> BaseModel:
        """Arguments -> the tool's input model, or InvalidInput naming the first bad field."""
        from pydantic import ValidationError

        t = self.get(name)
        try:
            return t.input_model.model_validate(arguments or {})
        except ValidationError as exc:
            errors = exc.errors(include_url=False)
            first = errors[0]
            path = ".".join(str(p) for p in first["loc"]) or "(root)"
            raise InvalidInput(
                f"invalid argument {path!r} for tool {name!r}: {first['msg']}",
                field=path,
                details={"errors": [{"field": ".".join(str(p) for p in e["loc"]), "message": e["msg"],
                                     "type": e["type"]} for e in errors]},
            ) from None
