"""A client side of the MCP tasks extension, over the SDK's ClientExtension interface: what any MCP
client that supports ``io.modelcontextprotocol/tasks`` does with a task handle (poll tasks/get at the
server's pollIntervalMs until the task is terminal, then use its result). Written from the spec text, not
from the server's code, so the server's tests exercise it as a client would."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar, Literal

import anyio
from mcp.client.extension import ClaimContext, ClientExtension, ResultClaim
from mcp.client.session import ClientSession
from mcp_types import CallToolResult, Request, RequestParams, Result

TASKS = "io.modelcontextprotocol/tasks"


class TaskHandle(Result):
    result_type: Literal["task"] = "task"
    task_id: str
    status: str
    created_at: str
    last_updated_at: str
    ttl_ms: int | None = None
    poll_interval_ms: int | None = None
    status_message: str | None = None


class TaskState(Result):
    """tasks/get's DetailedTask (resultType "complete")."""

    task_id: str
    status: str
    poll_interval_ms: int | None = None
    status_message: str | None = None
    result: dict[str, Any] | None = None
    error: dict[str, Any] | None = None


class TaskIdParams(RequestParams):
    task_id: str


class GetTask(Request[TaskIdParams, Literal["tasks/get"]]):
    method: Literal["tasks/get"] = "tasks/get"
    name_param: ClassVar[str | None] = "taskId"  # the spec's Mcp-Name routing header


class CancelTask(Request[TaskIdParams, Literal["tasks/cancel"]]):
    method: Literal["tasks/cancel"] = "tasks/cancel"
    name_param: ClassVar[str | None] = "taskId"


class Ack(Result):
    pass


async def get_task(session: ClientSession, task_id: str) -> TaskState:
    return await session.send_request(GetTask(params=TaskIdParams(task_id=task_id)), TaskState)


async def cancel_task(session: ClientSession, task_id: str) -> None:
    await session.send_request(CancelTask(params=TaskIdParams(task_id=task_id)), Ack)


async def wait_for(session: ClientSession, task_id: str, timeout_s: float = 60.0) -> TaskState:
    """Poll at the interval the server asks for until the task is terminal (bounded)."""
    with anyio.fail_after(timeout_s):
        while True:
            state = await get_task(session, task_id)
            if state.status in ("completed", "failed", "cancelled"):
                return state
            await anyio.sleep((state.poll_interval_ms or 500) / 1000)


class TasksClient(ClientExtension):
    identifier = TASKS

    def __init__(self) -> None:
        self.handles: list[TaskHandle] = []  # every handle the server returned (the test reads them)
        self.states: list[TaskState] = []

    def claims(self) -> Sequence[ResultClaim[Any]]:
        return (ResultClaim(result_type="task", model=TaskHandle, resolve=self._resolve),)

    async def _resolve(self, handle: TaskHandle, ctx: ClaimContext) -> CallToolResult:
        self.handles.append(handle)
        state = await wait_for(ctx.session, handle.task_id)
        self.states.append(state)
        if state.status != "completed" or state.result is None:
            raise RuntimeError(f"task {handle.task_id} ended {state.status}: {state.status_message}")
        return CallToolResult.model_validate(state.result)
