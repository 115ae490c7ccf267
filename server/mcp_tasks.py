"""The MCP tasks extension (``io.modelcontextprotocol/tasks``, 2026-07-28; spec text: the
modelcontextprotocol/ext-tasks repository) over the SDK's extension interface (mcp/server/extension.py).

A client that declares the extension on a ``tools/call`` of a long tool (run_policy, hold_position,
execute_bridge, the evolution validations) gets a task handle at once (``resultType: "task"``) instead
of a request held open for minutes; it polls ``tasks/get`` (every ``pollIntervalMs``), reads the final
``CallToolResult`` there (``status: "completed"``, a tool error included as ``isError``), or sends
``tasks/cancel``. The work runs in the server's job store (server/jobs.py), recorded before the handle
is returned. Every other call, and every call of a client without the extension, is answered as
before (blocking, with progress notifications).

Errors per the spec: an unknown task (or another client's) is -32602; ``tasks/*`` from a client that
did not declare the extension is -32021.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from mcp.server.context import CallNext, HandlerResult, ServerRequestContext
from mcp.server.extension import Extension, MethodBinding
from mcp.server.mcpserver.server import require_client_extension
from mcp.shared.exceptions import MCPError
from mcp_types import INTERNAL_ERROR, INVALID_PARAMS, CallToolRequestParams, CallToolResult, RequestParams
from mcp_types.version import MODERN_PROTOCOL_VERSIONS
from pydantic import Field

from core.errors import RoboHarnessError
from server.errors import envelope
from server.jobs import Job, JobStore, UnknownJob
from server.mcp_calls import error_result, principal
from tools.registry import ToolRegistry

TASKS_EXTENSION = "io.modelcontextprotocol/tasks"
PROGRESS_META_KEY = "roboharness/progress"


class TaskParams(RequestParams):
    task_id: str = Field(min_length=1, max_length=128, description="the task's id, from its handle")


class UpdateTaskParams(TaskParams):
    input_responses: dict[str, Any] = Field(default_factory=dict, description="answers to inputRequests")


class TasksExtension(Extension):
    identifier = TASKS_EXTENSION

    def __init__(self, registry: ToolRegistry, jobs: JobStore, result_of: Callable[[Job], CallToolResult]):
        self.registry = registry
        self.jobs = jobs
        self.result_of = result_of  # a finished job's CallToolResult, as a blocking call would answer

    def methods(self) -> Sequence[MethodBinding]:
        return (MethodBinding("tasks/get", TaskParams, self._get),
                MethodBinding("tasks/cancel", TaskParams, self._cancel),
                MethodBinding("tasks/update", UpdateTaskParams, self._update))

    async def intercept_tool_call(self, params: CallToolRequestParams, ctx: ServerRequestContext[Any, Any],
                                  call_next: CallNext) -> HandlerResult:
        if not declared(ctx):
            return await call_next(ctx)
        try:
            tool = self.registry.get(params.name)
        except RoboHarnessError:
            return await call_next(ctx)  # the adapter answers the unknown name as usual
        if not tool.long_running:
            return await call_next(ctx)
        try:
            job = self.jobs.submit(tool, params.arguments or {}, principal(ctx))
        except RoboHarnessError as exc:  # a bad argument or a full store: answered now, no task
            return error_result(exc)
        return {"resultType": "task", **self._task(job)}

    def _task(self, job: Job) -> dict[str, Any]:
        """The spec's Task (a DetailedTask once terminal) for a job."""
        s = job.snapshot()
        task: dict[str, Any] = {"taskId": s["job_id"], "status": s["status"], "createdAt": s["created_at"],
                                "lastUpdatedAt": s["last_updated_at"], "ttlMs": s["ttl_ms"],
                                "pollIntervalMs": s["poll_interval_ms"]}
        if s["status_message"]:
            task["statusMessage"] = s["status_message"]
        if s["progress"] is not None:
            task["_meta"] = {PROGRESS_META_KEY: {"progress": s["progress"], "total": s["total"]}}
        if job.status == "completed":
            task["result"] = self.result_of(job).model_dump(by_alias=True, mode="json", exclude_none=True)
        elif job.status == "failed":
            env, _ = envelope(job.error or RoboHarnessError("the job failed"))
            task["statusMessage"] = env["error"]["message"]
            task["error"] = {"code": INTERNAL_ERROR, "message": env["error"]["message"]}
        return task

    def _job(self, ctx: ServerRequestContext[Any, Any], task_id: str) -> Job:
        require_client_extension(ctx, TASKS_EXTENSION)
        try:
            return self.jobs.get(task_id, principal(ctx))
        except UnknownJob:
            raise MCPError(code=INVALID_PARAMS, message="Failed to retrieve task: Task not found") from None

    async def _get(self, ctx: ServerRequestContext[Any, Any], params: TaskParams) -> dict[str, Any]:
        return {"resultType": "complete", **self._task(self._job(ctx, params.task_id))}

    async def _cancel(self, ctx: ServerRequestContext[Any, Any], params: TaskParams) -> dict[str, Any]:
        job = self._job(ctx, params.task_id)
        self.jobs.cancel(job.job_id, job.owner)
        return {"resultType": "complete"}

    async def _update(self, ctx: ServerRequestContext[Any, Any], params: UpdateTaskParams) -> dict[str, Any]:
        self._job(ctx, params.task_id)  # no tool asks for input: nothing is outstanding, responses are ignored
        return {"resultType": "complete"}


def declared(ctx: ServerRequestContext[Any, Any]) -> bool:
    """Whether this request's client declared the extension (2026-07-28 requests carry it in _meta)."""
    if ctx.protocol_version not in MODERN_PROTOCOL_VERSIONS:
        return False
    capabilities = ctx.session.client_capabilities
    return bool(capabilities and capabilities.extensions and TASKS_EXTENSION in capabilities.extensions)
