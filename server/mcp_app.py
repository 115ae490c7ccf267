"""The MCP adapter: an `MCPServer` whose tools, resources and prompts come from the registry and the
resource store. A short loop, not a second definition: list_tools maps each registry Tool to its MCP
schema once; call_tool runs the registry's Tool (tools/registry.py: validation, the handler with the request's
progress and cancellation, result validation) and maps core.errors exceptions to ``isError``
results carrying the error envelope.
"""

from __future__ import annotations

import asyncio
import logging
import time
import warnings
import weakref
from contextlib import AsyncExitStack
from typing import Any, cast

import anyio
import anyio.to_thread
from mcp.server.lowlevel.helper_types import ReadResourceContents
from mcp.server.lowlevel.server import NotificationOptions
from mcp.server.mcpserver import MCPServer
from mcp.server.mcpserver.context import Context
from mcp.server.models import InitializationOptions
from mcp.shared.exceptions import MCPDeprecationWarning, MCPError
from mcp.shared.subscriptions import ResourceUpdated
from mcp_types import (
    INVALID_PARAMS,
    CallToolResult,
    CompleteRequestParams,
    CompleteResult,
    Completion,
    DiscoverResult,
    EmptyResult,
    GetPromptResult,
    ListResourcesResult,
    PaginatedRequestParams,
    PromptArgument,
    PromptMessage,
    RequestParams,
    ResourceTemplate,
    ServerCapabilities,
    SetLevelRequestParams,
    SubscribeRequestParams,
    TextContent,
    ToolAnnotations,
    UnsubscribeRequestParams,
)
from mcp_types import Prompt as MCPPrompt
from mcp_types import Resource as MCPResource
from mcp_types import Tool as MCPTool
from mcp_types.version import HANDSHAKE_PROTOCOL_VERSIONS, MODERN_PROTOCOL_VERSIONS

from core.errors import RoboHarnessError, UnknownResource
from server.errors import ERROR_SCHEMA, ERROR_SCHEMA_META_KEY
from server.jobs import Job, JobStore
from server.mcp_calls import error_result, principal, tool_result
from server.mcp_tasks import TasksExtension
from server.stdio import AnsweringMalformed, loop_pipes, native_stdio_possible
from tools.context import LOCAL_PRINCIPAL, ToolContext
from tools.registry import Tool, ToolRegistry
from tools.resources import ResourceStore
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

    out: dict[str, Any] = walk(schema, ())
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


class RoboHarnessMCP(MCPServer):
    """The registry served over MCP. Transports (stdio, streamable HTTP, in-process) all use this object."""

    def __init__(self, registry: ToolRegistry, context: ToolContext, *, log_level: str = "WARNING"):
        # Only results whose schema can hold a ResourceRef are walked for resource links.
        self._has_links = {t.name: "ResourceRef" in t.output_schema().get("$defs", {}) for t in registry}
        self.jobs = JobStore(context)  # long calls run as tasks (MCP) or jobs (HTTP) live here
        tasks = TasksExtension(registry, self.jobs, self.job_result)
        super().__init__(name="roboharness", title="RoboHarness", version="0.1.0", instructions=INSTRUCTIONS,
                         log_level=log_level.upper(), extensions=[tasks])  # type: ignore[arg-type]
        self.registry = registry
        self.context = context
        self._tools = [mcp_tool(t) for t in registry]
        self._schemas = {t.name: dict(m.input_schema) for t, m in zip(registry, self._tools, strict=True)}
        self._subscribers: dict[str, weakref.WeakSet[Any]] = {}
        self._levels: weakref.WeakKeyDictionary[Any, int] = weakref.WeakKeyDictionary()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._pending: set[asyncio.Task[None]] = set()
        low = self._lowlevel_server
        low.add_request_handler("resources/subscribe", SubscribeRequestParams, self._subscribe)
        low.add_request_handler("resources/unsubscribe", UnsubscribeRequestParams, self._unsubscribe)
        low.add_request_handler("logging/setLevel", SetLevelRequestParams, self._set_level)
        low.add_request_handler("resources/list", PaginatedRequestParams, self._list_resources)
        low.add_request_handler("completion/complete", CompleteRequestParams, self._complete)
        low.add_request_handler("server/discover", RequestParams, self._discover)
        self._resources().on_change(self._resource_changed)

    # -- capabilities ------------------------------------------------------------------------------
    def capabilities(self) -> ServerCapabilities:
        """What this server offers, the same for initialize (handshake era) and server/discover (2026-07-28).

        listChanged is false for tools, prompts and resources: no such list changes while the server runs
        except the live sessions' status resources, which a client learns of from start_session and
        watches by subscribing (resources.subscribe: updates are sent on both eras' channels)."""
        return self._lowlevel_server.get_capabilities(NotificationOptions())

    def create_initialization_options(self) -> InitializationOptions:
        return self._lowlevel_server.create_initialization_options(NotificationOptions())

    async def _discover(self, ctx: Any, params: RequestParams) -> DiscoverResult:
        # Every version served: the per-request era's, and the handshake versions initialize answers as
        # asked (an initialize naming 2026-07-28, which has no handshake, gets the latest handshake version:
        # the SDK's runner owns initialize and the spec's downward negotiation).
        return DiscoverResult(supported_versions=[*MODERN_PROTOCOL_VERSIONS, *reversed(HANDSHAKE_PROTOCOL_VERSIONS)],
                              capabilities=self.capabilities(), instructions=INSTRUCTIONS)

    def job_result(self, job: Job) -> CallToolResult:
        """A finished job's answer, exactly as the blocking call would have given it."""
        if job.output is not None:
            return tool_result(job.output, self._has_links.get(job.tool, False))
        return error_result(job.error or RoboHarnessError("the job ended without a result"))

    def close(self) -> None:
        """Cancel background jobs and stop their loop (the server is shutting down)."""
        self.jobs.close()

    # -- services --------------------------------------------------------------------------------
    def _resources(self) -> ResourceStore:
        return cast(ResourceStore, self.context.service("resources"))

    def _sessions(self) -> SessionManager:
        return cast(SessionManager, self.context.service("sessions"))

    # -- transports ------------------------------------------------------------------------------
    async def run_stdio_async(self) -> None:
        """stdio with the pipes driven by the event loop when they are pipes (server/stdio.py), else the
        SDK's thread-based transport; the SDK's stdio_server() frames the messages either way, and a
        malformed line gets its JSON-RPC error (AnsweringMalformed)."""
        from mcp.server.stdio import stdio_server

        low = self._lowlevel_server
        async with AsyncExitStack() as stack:
            if native_stdio_possible():
                stdin, stdout = await stack.enter_async_context(loop_pipes())
                streams = stdio_server(stdin=stdin, stdout=stdout)  # type: ignore[arg-type]
            else:
                streams = stdio_server()
            read_stream, write_stream = await stack.enter_async_context(streams)
            await low.run(AnsweringMalformed(read_stream, write_stream), write_stream,
                          self.create_initialization_options())

    # -- tools -----------------------------------------------------------------------------------
    async def list_tools(self) -> list[MCPTool]:
        return self._tools

    def _tool_input_schema(self, name: str) -> dict[str, Any] | None:
        return self._schemas.get(name)

    async def call_tool(self, name: str, arguments: dict[str, Any], context: Context[Any, Any] | None = None,
                        ) -> CallToolResult:
        self._remember_loop()
        started = time.perf_counter()
        rctx = context._request_context if context is not None else None  # noqa: SLF001 - may be None in-process
        progress = context.report_progress if context is not None and rctx is not None else None
        try:
            out = await self.registry.call(name, arguments, self.context, progress=progress,
                                           principal=principal(rctx))
        except RoboHarnessError as exc:
            failed = error_result(exc)
            await self._log(context, "warning", {"tool": name, "error": exc.code})
            return failed
        await self._log(context, "info", {"tool": name, "ms": round(1000 * (time.perf_counter() - started), 2)})
        return tool_result(out, self._has_links.get(name, False))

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
    async def list_resources(self, who: str = LOCAL_PRINCIPAL) -> list[MCPResource]:
        """The resources ``who`` may see (the cards, the prompts, their own sessions' items)."""
        return [MCPResource(uri=r.uri, name=r.name, description=r.description or None, mime_type=r.mime_type,
                            size=r.size_bytes or None) for r in self._resources().list(who)]

    async def _list_resources(self, ctx: Any, params: PaginatedRequestParams) -> ListResourcesResult:
        return ListResourcesResult(resources=await self.list_resources(principal(ctx)))

    async def list_resource_templates(self) -> list[ResourceTemplate]:
        return [ResourceTemplate(uri_template=u, name=n, mime_type=m, description=d) for u, n, m, d in TEMPLATES]

    async def read_resource(self, uri: Any, context: Context[Any, Any] | None = None) -> list[ReadResourceContents]:
        who = principal(context._request_context if context is not None else None)  # noqa: SLF001
        try:
            content, mime = await anyio.to_thread.run_sync(self._resources().read, str(uri), who)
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
    async def _complete(self, ctx: Any, params: CompleteRequestParams) -> CompleteResult:
        resolved = dict(params.context.arguments or {}) if params.context is not None else {}
        completion = await anyio.to_thread.run_sync(self._completion_values, params.argument.name,
                                                    params.argument.value or "", resolved, principal(ctx))
        return CompleteResult(completion=completion)

    def _completion_values(self, name: str, prefix: str, resolved: dict[str, str],
                           who: str = LOCAL_PRINCIPAL) -> Completion:
        try:
            values = self._completion_choices(name, resolved, who)
        except RoboHarnessError:  # e.g. an unknown suite typed so far: nothing to complete
            values = []
        matches = sorted(v for v in set(values) if v.startswith(prefix))
        return Completion(values=matches[:100], total=len(matches), has_more=len(matches) > 100)

    def _completion_choices(self, name: str, resolved: dict[str, str], who: str) -> list[str]:
        values: list[str]
        if name == "session_id":  # only the caller's own: another client's ids are never shown
            values = self._sessions().live_ids(who)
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

