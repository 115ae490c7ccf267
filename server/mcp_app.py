"""The MCP adapter: an `MCPServer` whose tools, resources and prompts come from the registry and the
resource store. A short loop, not a second definition: list_tools maps each registry Tool to its MCP
schema once; call_tool validates with the registry, runs the sync handler in a worker thread with a
per-call ToolContext whose progress/cancel hooks are bridged to the MCP request, and maps
core.errors exceptions to ``isError`` results carrying the error envelope.
"""

from __future__ import annotations

import asyncio
import functools
import logging
import threading
import time
import warnings
import weakref
from collections.abc import Iterable
from typing import Any

import anyio
import anyio.from_thread
import anyio.to_thread
from mcp.server.lowlevel.helper_types import ReadResourceContents
from mcp.server.mcpserver import MCPServer
from mcp.server.mcpserver.context import Context
from mcp.shared.exceptions import MCPDeprecationWarning, MCPError
from mcp.shared.subscriptions import ResourceUpdated
from mcp_types import (
    INVALID_PARAMS,
    CallToolResult,
    Completion,
    EmptyResult,
    GetPromptResult,
    PromptArgument,
    PromptMessage,
    ResourceLink,
    ResourceTemplate,
    SetLevelRequestParams,
    SubscribeRequestParams,
    TextContent,
    ToolAnnotations,
    UnsubscribeRequestParams,
)
from mcp_types import Prompt as MCPPrompt
from mcp_types import Resource as MCPResource
from mcp_types import Tool as MCPTool

from core.errors import InvalidInput, RoboHarnessError, UnknownResource
from server.encoding import EncodingCache
from server.errors import ERROR_SCHEMA, ERROR_SCHEMA_META_KEY, envelope, error_text
from server.stdio import loop_pipes, native_stdio_possible
from tools.context import ToolContext
from tools.registry import Tool, ToolRegistry
from tools.resources import ResourceRef, ResourceStore
from tools.sessions import SessionManager

log = logging.getLogger("roboharness.mcp")
# Handshake-era clients (2025-11-25) still use logging/setLevel; serving them is deliberate.
warnings.filterwarnings("ignore", message="The logging capability is deprecated", category=MCPDeprecationWarning)
RESOURCE_NOT_FOUND = -32002  # the MCP spec's code for resources/read of an unknown URI
LEVELS = ("debug", "info", "notice", "warning", "error", "critical", "alert", "emergency")

INSTRUCTIONS = """RoboHarness: plan long-horizon robot manipulation in a LIBERO/MuJoCo simulation by calling
tools. Read the agent prompts (prompts/list, resources roboharness://prompts/*) and the policy cards
(roboharness://cards/*). Typical flow: list_suites -> list_tasks -> start_session -> get_observation ->
(understanding checks, run_policy, ...) -> end_session. The episode is scored by the evaluator from the
task's hidden goal; no tool reveals it. Images and trajectories are returned as resource links; read them
only when you need them."""

TEMPLATES = (
    ("roboharness://sessions/{session_id}/status", "session status", "application/json",
     "live status of an episode session; subscribe to be told when it changes"),
    ("roboharness://sessions/{session_id}/frames/{frame}.png", "session frame", "image/png",
     "a camera frame stored by get_observation"),
    ("roboharness://sessions/{session_id}/video.mp4", "session video", "video/mp4", "an episode recording"),
    ("roboharness://sessions/{session_id}/trajectories/{name}.json", "trajectory", "application/json",
     "a recorded trajectory"),
    ("roboharness://cards/{policy}", "policy card", "text/markdown", "a policy's capability card"),
    ("roboharness://prompts/{prompt}", "agent prompt", "text/markdown", "guidance written for the agent"),
)


def inline_refs(schema: dict[str, Any]) -> dict[str, Any]:
    """The schema with local ``#/$defs/...`` references replaced by their definitions.

    Why: many agent clients handle ``$ref`` poorly or not at all, and validating a result against a
    flat schema is cheaper for every client on every call. A recursive model keeps its reference.
    """
    defs = schema.get("$defs", {})

    def walk(node: Any, seen: tuple[str, ...]) -> Any:
        if isinstance(node, dict):
            ref = node.get("$ref")
            if isinstance(ref, str) and ref.startswith("#/$defs/"):
                name = ref[len("#/$defs/"):]
                if name in defs and name not in seen:
                    merged = {**walk(defs[name], (*seen, name)), **{k: walk(v, seen) for k, v in node.items()
                                                                    if k != "$ref"}}
                    return merged
                return node
            return {k: walk(v, seen) for k, v in node.items() if k != "$defs"}
        if isinstance(node, list):
            return [walk(v, seen) for v in node]
        return node

    out = walk(schema, ())
    if _has_ref(out):  # a recursive model: keep the definitions its references point to
        out["$defs"] = defs
    return out


def _has_ref(node: Any) -> bool:
    if isinstance(node, dict):
        return "$ref" in node or any(_has_ref(v) for v in node.values())
    if isinstance(node, list):
        return any(_has_ref(v) for v in node)
    return False


def mcp_tool(t: Tool) -> MCPTool:
    a = t.annotations()
    return MCPTool(
        name=t.name, title=a["title"], description=t.description, input_schema=inline_refs(t.input_schema()),
        output_schema=inline_refs(t.output_schema()),
        annotations=ToolAnnotations(title=a["title"], read_only_hint=a["readOnlyHint"],
                                    destructive_hint=a["destructiveHint"], idempotent_hint=a["idempotentHint"],
                                    open_world_hint=a["openWorldHint"]),
        _meta={"roboharness/group": t.group, "roboharness/longRunning": t.long_running,
               ERROR_SCHEMA_META_KEY: ERROR_SCHEMA},
    )


def _links(value: Any) -> Iterable[ResourceRef]:
    """Every ResourceRef inside a result, so the MCP content can carry proper resource links."""
    if isinstance(value, ResourceRef):
        yield value
    elif hasattr(value, "__pydantic_fields__") and not isinstance(value, type):
        for name in type(value).model_fields:
            yield from _links(getattr(value, name))
    elif isinstance(value, list | tuple):
        for v in value:
            yield from _links(v)
    elif isinstance(value, dict):
        for v in value.values():
            yield from _links(v)


ERROR_META_KEY = "roboharness/error"


def error_result(exc: BaseException) -> CallToolResult:
    """An isError result: readable text for the agent, the envelope under ``_meta`` for programs.

    No structuredContent: clients validate it against the tool's output schema, which describes success.
    """
    env, _ = envelope(exc)
    return CallToolResult(content=[TextContent(type="text", text=error_text(env))], is_error=True,
                          _meta={ERROR_META_KEY: env["error"]})


class RoboHarnessMCP(MCPServer):
    """The registry served over MCP. Transports (stdio, streamable HTTP, in-process) all use this object."""

    def __init__(self, registry: ToolRegistry, context: ToolContext, *, log_level: str = "WARNING"):
        super().__init__(name="roboharness", title="RoboHarness", version="0.1.0", instructions=INSTRUCTIONS,
                         log_level=log_level.upper())  # type: ignore[arg-type]
        self.registry = registry
        self.context = context
        self._tools = [mcp_tool(t) for t in registry]
        self._schemas = {t.name: dict(m.input_schema) for t, m in zip(registry, self._tools, strict=True)}
        # Only results whose schema can hold a ResourceRef are walked for resource links.
        self._has_links = {t.name: "ResourceRef" in t.output_schema().get("$defs", {}) for t in registry}
        self._encodings = EncodingCache()
        self._subscribers: dict[str, weakref.WeakSet[Any]] = {}
        self._levels: weakref.WeakKeyDictionary[Any, int] = weakref.WeakKeyDictionary()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._pending: set[asyncio.Task[None]] = set()
        low = self._lowlevel_server
        low.add_request_handler("resources/subscribe", SubscribeRequestParams, self._subscribe)
        low.add_request_handler("resources/unsubscribe", UnsubscribeRequestParams, self._unsubscribe)
        low.add_request_handler("logging/setLevel", SetLevelRequestParams, self._set_level)
        self.completion()(self._complete)
        self._resources().on_change(self._resource_changed)

    # -- services --------------------------------------------------------------------------------
    def _resources(self) -> ResourceStore:
        return self.context.service("resources")

    def _sessions(self) -> SessionManager:
        return self.context.service("sessions")

    # -- transports ------------------------------------------------------------------------------
    async def run_stdio_async(self) -> None:
        """stdio with the pipes driven by the event loop when they are pipes (server/stdio.py), else the
        SDK's thread-based transport; the SDK's stdio_server() frames the messages either way."""
        from mcp.server.stdio import stdio_server


        low = self._lowlevel_server
        if not native_stdio_possible():
            await super().run_stdio_async()
            return
        async with loop_pipes() as (stdin, stdout), \
                stdio_server(stdin=stdin, stdout=stdout) as (read_stream, write_stream):  # type: ignore[arg-type]
            await low.run(read_stream, write_stream, low.create_initialization_options())

    # -- tools -----------------------------------------------------------------------------------
    async def list_tools(self) -> list[MCPTool]:
        return self._tools

    def _tool_input_schema(self, name: str) -> dict[str, Any] | None:
        return self._schemas.get(name)

    async def call_tool(self, name: str, arguments: dict[str, Any], context: Context[Any, Any] | None = None,
                        ) -> CallToolResult:
        self._remember_loop()
        started = time.perf_counter()
        try:
            t = self.registry.get(name)
            inp = self.registry.validate(name, arguments)
        except (InvalidInput, RoboHarnessError) as exc:
            return error_result(exc)
        cancel = threading.Event()
        rctx = context._request_context if context is not None else None  # noqa: SLF001 - may be None in-process

        def progress(done: float, total: float | None, message: str | None) -> None:
            if context is None or rctx is None or cancel.is_set():
                return
            try:
                anyio.from_thread.run(context.report_progress, done, total, message)
            except Exception:  # a closed stream must not kill the handler; the result still matters
                log.debug("progress notification dropped", exc_info=True)

        child = self.context.child(progress if t.long_running else None, cancel.is_set)
        try:
            # A cached answer (Tool.fast) is served on the loop: the worker-thread hop costs more than it.
            result = t.fast(inp, child) if t.fast is not None else None
            encoded = self._encodings.get(result) if result is not None else None
            if encoded is not None:
                data, text = encoded
            else:
                fast = result is not None
                if result is None:
                    result = await anyio.to_thread.run_sync(functools.partial(t.handler, inp, child),
                                                            abandon_on_cancel=True)
                model = t.result_model.model_validate(result)  # an instance of the model passes through as is
                data = model.model_dump(mode="json")
                # The text block carries the same JSON (the spec's backwards-compatible form). pydantic's own
                # encoder writes it ~10x faster than json.dumps over the dumped dict (which escapes non-ASCII).
                text = model.model_dump_json()
                if fast:
                    self._encodings.put(result, (data, text))
        except anyio.get_cancelled_exc_class():
            cancel.set()  # the worker stops at its next check_cancelled(); the session lock is released then
            raise
        except Exception as exc:  # noqa: BLE001 - mapped to an envelope; unexpected ones are logged there
            failed = error_result(exc)
            await self._log(context, "warning", {"tool": name, "error": (failed.meta or {})[ERROR_META_KEY]["code"]})
            return failed
        content: list[Any] = [TextContent(type="text", text=text)]
        for ref in (_links(result) if self._has_links.get(name) else ()):
            content.append(ResourceLink(type="resource_link", uri=ref.uri, name=ref.name, mime_type=ref.mime_type,
                                        description=ref.description or None, size=ref.size_bytes))
        await self._log(context, "info", {"tool": name, "ms": round(1000 * (time.perf_counter() - started), 2)})
        return CallToolResult(content=content, structured_content=data)

    # -- logging/setLevel ------------------------------------------------------------------------
    async def _set_level(self, ctx: Any, params: SetLevelRequestParams) -> EmptyResult:
        self._levels[_connection(ctx)] = LEVELS.index(params.level)
        return EmptyResult()

    async def _log(self, context: Context[Any, Any] | None, level: str, data: Any) -> None:
        rctx = context._request_context if context is not None else None  # noqa: SLF001
        if rctx is None:
            return
        threshold = self._levels.get(_connection(rctx), LEVELS.index("warning"))
        if LEVELS.index(level) < threshold:
            return
        try:
            await rctx.session.send_log_message(level=level, data=data, logger="roboharness.tools",  # type: ignore[arg-type]
                                                related_request_id=rctx.request_id)
        except Exception:
            log.debug("log notification dropped", exc_info=True)

    # -- resources -------------------------------------------------------------------------------
    async def list_resources(self) -> list[MCPResource]:
        return [MCPResource(uri=r.uri, name=r.name, description=r.description or None, mime_type=r.mime_type,
                            size=r.size_bytes or None) for r in self._resources().list()]

    async def list_resource_templates(self) -> list[ResourceTemplate]:
        return [ResourceTemplate(uri_template=u, name=n, mime_type=m, description=d) for u, n, m, d in TEMPLATES]

    async def read_resource(self, uri: Any, context: Context[Any, Any] | None = None) -> list[ReadResourceContents]:
        try:
            content, mime = await anyio.to_thread.run_sync(self._resources().read, str(uri))
        except UnknownResource as exc:
            raise MCPError(code=RESOURCE_NOT_FOUND, message=exc.message,
                           data={"uri": str(uri), "suggestions": exc.suggestions}) from None
        except RoboHarnessError as exc:
            raise MCPError(code=INVALID_PARAMS, message=exc.message, data={"uri": str(uri)}) from None
        return [ReadResourceContents(content=content, mime_type=mime)]

    async def _subscribe(self, ctx: Any, params: SubscribeRequestParams) -> EmptyResult:
        self._remember_loop()
        self._subscribers.setdefault(str(params.uri), weakref.WeakSet()).add(_connection(ctx))
        return EmptyResult()

    async def _unsubscribe(self, ctx: Any, params: UnsubscribeRequestParams) -> EmptyResult:
        self._subscribers.get(str(params.uri), weakref.WeakSet()).discard(_connection(ctx))
        return EmptyResult()

    def _remember_loop(self) -> None:
        if self._loop is None:
            self._loop = asyncio.get_running_loop()

    def _resource_changed(self, uri: str) -> None:
        """Called from any thread when a resource changes: notify subscribers on the server's loop."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return

        def schedule() -> None:
            task = loop.create_task(self._send_updated(uri))
            self._pending.add(task)
            task.add_done_callback(self._pending.discard)

        try:
            loop.call_soon_threadsafe(schedule)
        except RuntimeError:  # the loop stopped between the check and the call
            pass

    async def _send_updated(self, uri: str) -> None:
        for connection in list(self._subscribers.get(uri, ())):
            try:
                await connection.outbound.notify("notifications/resources/updated", {"uri": uri})
            except Exception:  # the client went away: forget it
                self._subscribers[uri].discard(connection)
        await self._subscriptions.publish(ResourceUpdated(uri=uri))

    # -- prompts ---------------------------------------------------------------------------------
    async def list_prompts(self) -> list[MCPPrompt]:
        return [MCPPrompt(name=name, title=name.replace("_", " "), description=_first_line(path.read_text()),
                          arguments=[PromptArgument(name="task", required=False,
                                                    description="the task instruction you are working on")])
                for name, path in self._resources().prompts().items()]

    async def get_prompt(self, name: str, arguments: dict[str, Any] | None = None,
                         context: Context[Any, Any] | None = None) -> GetPromptResult:
        prompts = self._resources().prompts()
        if name not in prompts:
            exc = UnknownResource(name, prompts, field="name")
            raise MCPError(code=INVALID_PARAMS, message=exc.message.replace("resource", "prompt", 1))
        text = prompts[name].read_text(encoding="utf-8")
        if arguments and arguments.get("task"):
            text += f"\n\n## Your task\n\n{arguments['task']}\n"
        return GetPromptResult(description=_first_line(text),
                               messages=[PromptMessage(role="user", content=TextContent(type="text", text=text))])

    # -- completion ------------------------------------------------------------------------------
    async def _complete(self, ref: Any, argument: Any, context: Any) -> Completion | None:
        return await anyio.to_thread.run_sync(self._completion_values, argument.name, argument.value or "",
                                              dict(getattr(context, "arguments", None) or {}))

    def _completion_values(self, name: str, prefix: str, resolved: dict[str, str]) -> Completion:
        try:
            values = self._completion_choices(name, resolved)
        except RoboHarnessError:  # e.g. an unknown suite typed so far: nothing to complete
            values = []
        matches = sorted(v for v in set(values) if v.startswith(prefix))
        return Completion(values=matches[:100], total=len(matches), has_more=len(matches) > 100)

    def _completion_choices(self, name: str, resolved: dict[str, str]) -> list[str]:
        values: list[str]
        if name == "session_id":
            values = self._sessions().live_ids()
        elif name == "suite":
            values = self._sessions().list_suites()
        elif name == "task":
            suites = [resolved["suite"]] if resolved.get("suite") else self._sessions().list_suites()
            values = [t.name for s in suites for t in self._sessions().list_tasks(s)]
        elif name in ("policy", "card"):
            values = list(self._resources().cards())
        elif name in ("prompt", "name"):
            values = list(self._resources().prompts())
        else:
            values = []
        return values


def _connection(ctx: Any) -> Any:
    """The client connection behind a request (stable across its requests; ServerSession is per request)."""
    return ctx.session._connection  # noqa: SLF001 - the SDK exposes no public handle for it


def _first_line(text: str) -> str:
    for line in text.splitlines():
        line = line.strip().lstrip("#").strip()
        if line and not line.startswith("---"):
            return line[:200]
    return ""

