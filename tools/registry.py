"""One registry of tools. A tool is a record: name, group, description for the agent, input and
result models (their JSON schemas are the MCP input/output schemas and the OpenAPI bodies), a
handler and MCP annotations. Transports (server/) are thin loops over this registry.

A tool runs itself (:meth:`Tool.run`, as the MCP SDK's ``Tool.run`` does):

    arguments ─▶ input model ─▶ handler(input, per-call context) ─▶ result model ─▶ ToolOutput
         (InvalidInput, naming       (worker thread; progress and         (a crash becomes
          the first bad field)        cancellation ride on the context)    InternalError)

MCP, the HTTP API and its NDJSON stream all call it, so validation, progress, cancellation, the fast
path and the encoding cache cannot differ between transports; only ``core.errors`` leaves it.

Tool modules declare ``TOOLS: list[Tool]`` built with :func:`tool`; ``tools.catalog`` lists the modules.
"""

from __future__ import annotations

import functools
import inspect
import logging
import threading
from collections.abc import Callable, Coroutine, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import anyio
import anyio.from_thread
import anyio.to_thread
import pydantic_core
from pydantic import BaseModel, ValidationError

from core.errors import InternalError, InvalidInput, RoboHarnessError, UnknownTool
from tools.context import ToolContext
from tools.encoding import EncodingCache

GROUPS = ("session", "policies", "understanding", "memory", "bridge", "evolution", "safety")
# Far above any honest call (the largest inputs are a routing rule and a few 500-character texts), far
# below what would cost seconds to validate or embed; every transport gets the same bound.
MAX_ARGUMENT_BYTES = 64 * 1024
log = logging.getLogger("roboharness.tools")

# (done, total, message), awaited on the caller's event loop: a transport's progress notification.
Progress = Callable[[float, float | None, str | None], Coroutine[Any, Any, None]]


class ToolOutput:
    """A tool's validated result with its two JSON forms (the structured dict and the JSON text), each
    made once and only when a transport asks for it: HTTP sends only the text, MCP both."""

    __slots__ = ("model", "_data", "_text")

    def __init__(self, model: BaseModel, data: dict[str, Any] | None = None, text: str | None = None):
        self.model = model
        self._data = data
        self._text = text

    @property
    def data(self) -> dict[str, Any]:
        if self._data is None:
            self._data = self.model.model_dump(mode="json")
        return self._data

    @property
    def text(self) -> str:
        if self._text is None:
            # pydantic's own encoder writes this ~10x faster than json.dumps over the dumped dict.
            self._text = self.model.model_dump_json()
        return self._text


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
    # is not at hand. Tool.run calls it on the event loop and falls back to ``handler`` in a worker
    # thread on None. It must never do I/O beyond a stat, nor take a lock another thread may hold long.
    # Why: for a cached read (a policy card) the thread hop costs more than the work itself.
    fast: Callable[[Any, Any], BaseModel | None] | None = None
    encodings: EncodingCache = field(default_factory=EncodingCache, compare=False, repr=False)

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

    def validate(self, arguments: Mapping[str, Any] | bytes | None) -> BaseModel:
        """Arguments (a JSON object, as parsed or as raw bytes) -> the tool's input model, or InvalidInput
        naming the first bad field.

        Validated as JSON, strictly: no type is coerced into another (``true`` is not task 1, ``"3"`` is not
        seed 3; ``3.0`` is 3, as JSON Schema has it), and whatever the transport, the arguments are at most
        MAX_ARGUMENT_BYTES long.
        """
        raw = _json_bytes(arguments)
        if len(raw) > MAX_ARGUMENT_BYTES:
            raise InvalidInput(f"the arguments of {self.name!r} are {len(raw)} bytes of JSON; at most "
                               f"{MAX_ARGUMENT_BYTES} are accepted", field="(root)",
                               details={"bytes": len(raw), "max_bytes": MAX_ARGUMENT_BYTES})
        try:
            return self.input_model.model_validate_json(raw, strict=True)
        except ValidationError as exc:
            errors = exc.errors(include_url=False)
            first = errors[0]
            path = field_path(first["loc"])
            raise InvalidInput(
                f"invalid argument {path!r} for tool {self.name!r}: {first['msg']}",
                field=path,
                details={"errors": [{"field": field_path(e["loc"]), "message": e["msg"], "type": e["type"]}
                                    for e in errors]},
            ) from None

    async def run(self, arguments: Mapping[str, Any] | bytes | None, context: ToolContext, *,
                  progress: Progress | None = None, principal: str | None = None) -> ToolOutput:
        """Validate, call the handler with a per-call view of ``context``, validate its result.

        Raises only core.errors exceptions (a crash is logged here and becomes InternalError) or the
        event loop's cancellation. Cancelling the caller's scope sets the call's cancellation flag: the
        handler stops at its next ``check_cancelled()`` (freeing its session) while the caller returns
        at once. ``progress`` is awaited on the caller's loop for each report of a long tool; reports
        made after a cancellation, or that fail to send, are dropped (the result still matters).
        ``principal`` is the client the call comes from (tools/context.py); the handler's services are
        that client's views.
        """
        inp = self.validate(arguments)
        cancel = threading.Event()
        report = _reporter(progress, cancel) if progress is not None and self.long_running else None
        call = context.child(report, cancel.is_set, principal)
        try:
            if self.fast is not None:
                cached = self.fast(inp, call)
                if cached is not None:
                    return self._encoded(cached)
            result = await anyio.to_thread.run_sync(functools.partial(self.handler, inp, call),
                                                    abandon_on_cancel=True)
            return ToolOutput(self.result_model.model_validate(result))  # an instance passes through as is
        except anyio.get_cancelled_exc_class():
            cancel.set()
            raise
        except RoboHarnessError:
            raise
        except Exception as exc:  # noqa: BLE001 - the one place a crash is turned into the error tree
            known = _only_known(exc)
            if known is not None:
                raise known from None
            log.error("tool %s failed with an unexpected %s", self.name, type(exc).__name__, exc_info=exc)
            raise InternalError() from exc

    def _encoded(self, result: BaseModel) -> ToolOutput:
        """A fast path's answer: encoded once while the fast path keeps handing back the same instance."""
        hit = self.encodings.get(result)
        if hit is not None:
            return ToolOutput(result, *hit)
        out = ToolOutput(self.result_model.model_validate(result))
        self.encodings.put(result, (out.data, out.text))
        return out


_BRANCH_TAGS = frozenset({"str", "int", "float", "bool", "bytes", "none"})


def field_path(loc: tuple[int | str, ...]) -> str:
    """A validation error's location as the client's field path: ``task``, not ``task.constrained-str``
    (pydantic names the branch of a union it tried; no field name holds '-' or '[')."""
    parts = [str(p) for p in loc if not (isinstance(p, str) and (p in _BRANCH_TAGS or "-" in p or "[" in p))]
    return ".".join(parts) or "(root)"


def _json_bytes(arguments: Mapping[str, Any] | bytes | None) -> bytes:
    """The arguments as JSON text, integral numbers written as integers: JSON Schema's ``integer`` is
    any number without a fraction (``33.0`` is one), which strict validation alone would refuse. An
    absent or ``null`` body means no arguments."""
    try:
        parsed = pydantic_core.from_json(arguments) if isinstance(arguments, bytes) and arguments.strip() else arguments
    except ValueError as exc:
        raise InvalidInput(f"the arguments are not valid JSON: {exc}", field="(root)") from None
    try:
        return pydantic_core.to_json({} if parsed is None or parsed == b"" else _integral(parsed))
    except pydantic_core.PydanticSerializationError as exc:
        raise InvalidInput(f"the arguments are not JSON: {exc}", field="(root)") from None


def _integral(value: Any) -> Any:
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, dict):
        return {k: _integral(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_integral(v) for v in value]
    return value


def _reporter(progress: Progress, cancel: threading.Event) -> Callable[[float, float | None, str | None], None]:
    """The handler's ``report_progress`` (called in the worker thread) bridged to the caller's loop."""

    def report(done: float, total: float | None, message: str | None) -> None:
        if cancel.is_set():
            return
        try:
            anyio.from_thread.run(progress, done, total, message)
        except Exception:  # noqa: BLE001 - a closed stream must not kill the handler
            log.debug("progress report dropped", exc_info=True)

    return report


def _only_known(exc: BaseException) -> RoboHarnessError | None:
    """The one RoboHarnessError an exception group wraps (a library's task group around a known error)."""
    if isinstance(exc, RoboHarnessError):
        return exc
    if isinstance(exc, BaseExceptionGroup) and len(exc.exceptions) == 1:
        return _only_known(exc.exceptions[0])
    return None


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

    def __iter__(self) -> Iterator[Tool]:
        return iter(self._tools.values())

    def __len__(self) -> int:
        return len(self._tools)

    def names(self) -> list[str]:
        return list(self._tools)

    def validate(self, name: str, arguments: Mapping[str, Any] | bytes | None) -> BaseModel:
        """Arguments -> the named tool's input model, or InvalidInput naming the first bad field."""
        return self.get(name).validate(arguments)

    async def call(self, name: str, arguments: Mapping[str, Any] | bytes | None, context: ToolContext, *,
                   progress: Progress | None = None, principal: str | None = None) -> ToolOutput:
        """Look the tool up and run it (UnknownTool suggests the closest names)."""
        return await self.get(name).run(arguments, context, progress=progress, principal=principal)
