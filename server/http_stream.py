"""Progress for long tools over the plain HTTP API: ask with ``Accept: application/x-ndjson``.

MCP clients get progress notifications over streamable HTTP already; a program calling
``POST /tools/{name}`` for a long tool (run_policy, hold_position, execute_bridge, …) otherwise
waits in silence. With that Accept header the answer is a stream of JSON lines:

    {"progress": 10.0, "total": 400.0, "message": "tamp: step 10/400"}
    ...
    {"result": {...the tool's result model...}}        or        {"error": {...envelope...}, "status": 409}

The last line is always a result or an error. Closing the connection cancels the tool (it stops at
its next cancellation check and releases its session), as for the non-streaming route.
"""

from __future__ import annotations

import functools
import json
import threading
from collections.abc import AsyncIterator
from typing import Any

import anyio
import anyio.from_thread
import anyio.to_thread
from fastapi import Request
from fastapi.responses import StreamingResponse

from server.errors import envelope
from tools.context import ToolContext
from tools.registry import Tool

NDJSON = "application/x-ndjson"
BUFFER = 256  # progress lines held for a slow reader; beyond that the oldest news is dropped, never the result


def wants_stream(request: Request) -> bool:
    return NDJSON in request.headers.get("accept", "")


def stream_tool(t: Tool, inp: Any, context: ToolContext, request: Request) -> StreamingResponse:
    send, receive = anyio.create_memory_object_stream[dict[str, Any]](max_buffer_size=BUFFER)
    cancel = threading.Event()

    def progress(done: float, total: float | None, message: str | None) -> None:  # called in the worker thread
        line = {"progress": done, "total": total, "message": message}
        try:
            anyio.from_thread.run_sync(send.send_nowait, line)
        except (anyio.WouldBlock, anyio.ClosedResourceError, anyio.BrokenResourceError, RuntimeError):
            pass  # a slow or departed reader loses progress lines, not the call

    async def work() -> None:
        try:
            result = await anyio.to_thread.run_sync(functools.partial(t.handler, inp, context.child(
                progress, cancel.is_set)), abandon_on_cancel=True)
            last: dict[str, Any] = {"result": t.result_model.model_validate(result).model_dump(mode="json")}
        except anyio.get_cancelled_exc_class():
            cancel.set()  # the response is going away: the handler stops at its next check, freeing its session
            raise
        except Exception as exc:  # noqa: BLE001 - mapped to the envelope, as on the plain route
            env, status = envelope(exc)
            last = {**env, "status": status}
        try:
            await send.send(last)
        except (anyio.ClosedResourceError, anyio.BrokenResourceError):
            pass  # nobody is reading any more (the client went away)
        finally:
            send.close()

    async def watch() -> None:
        # Servers that drop writes to a departed client silently (uvicorn) never fail the stream: poll.
        while not cancel.is_set():
            if await request.is_disconnected():
                cancel.set()
                return
            await anyio.sleep(0.2)

    async def lines() -> AsyncIterator[str]:
        try:
            async with anyio.create_task_group() as tg:
                tg.start_soon(work)
                tg.start_soon(watch)
                async with receive:
                    async for item in receive:
                        yield json.dumps(item, separators=(",", ":")) + "\n"
                cancel.set()  # done: stop the watcher
        finally:
            cancel.set()  # a client that went away stops the tool at its next check

    return _CancellingStream(lines(), cancel, media_type=NDJSON, headers={"Cache-Control": "no-store"})


class _CancellingStream(StreamingResponse):
    """A StreamingResponse that cancels its tool however the response ends (done, client gone, error):
    Starlette stops iterating a departed client's stream without closing the generator, so its
    ``finally`` alone would run only at garbage collection."""

    def __init__(self, content: AsyncIterator[str], cancel: threading.Event, **kwargs: Any):
        super().__init__(content, **kwargs)
        self._cancel = cancel

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            self._cancel.set()
            aclose = getattr(self.body_iterator, "aclose", None)
            if aclose is not None:
                with anyio.CancelScope(shield=True):
                    await aclose()
