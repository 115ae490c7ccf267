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

import json
from collections.abc import AsyncIterator
from typing import Any

import anyio
from fastapi import Request
from fastapi.responses import StreamingResponse

from core.errors import RoboHarnessError
from server.errors import envelope
from tools.context import ToolContext
from tools.registry import Tool

NDJSON = "application/x-ndjson"
BUFFER = 256  # progress lines held for a slow reader; beyond that the oldest news is dropped, never the result


def stream_line_schema(result_model: type[Any], error_body: dict[str, Any]) -> dict[str, Any]:
    """The JSON schema of one line of the stream, for the OpenAPI document: a progress line, the result
    line (its ``result`` is the tool's application/json answer, ``result_model``) or the error line
    (``error_body``: the schema of the error envelope's body, as every route answers it)."""
    return {
        "description": "one JSON object per line: progress lines, then one result or error line",
        "oneOf": [
            {"type": "object", "title": "progress", "required": ["progress"], "additionalProperties": False,
             "properties": {"progress": {"type": "number"}, "total": {"type": ["number", "null"]},
                            "message": {"type": ["string", "null"]}}},
            {"type": "object", "title": "result", "required": ["result"], "additionalProperties": False,
             "properties": {"result": {"type": "object", "description": f"the tool's result ({result_model.__name__}), "
                                                                        "as the application/json answer"}}},
            {"type": "object", "title": "error", "required": ["error", "status"], "additionalProperties": False,
             "properties": {"status": {"type": "integer", "description": "the HTTP status the error would have had"},
                            "error": error_body}},
        ],
    }


def wants_stream(request: Request) -> bool:
    return NDJSON in request.headers.get("accept", "")


def stream_tool(t: Tool, arguments: bytes, context: ToolContext, request: Request,
                principal: str) -> StreamingResponse:
    """Tool.run with its progress sent as lines; the client going away cancels it."""
    send, receive = anyio.create_memory_object_stream[str](max_buffer_size=BUFFER)

    async def progress(done: float, total: float | None, message: str | None) -> None:
        try:
            send.send_nowait(_line({"progress": done, "total": total, "message": message}))
        except (anyio.WouldBlock, anyio.ClosedResourceError, anyio.BrokenResourceError):
            pass  # a slow or departed reader loses progress lines, not the call

    async def work() -> None:
        try:
            out = await t.run(arguments, context, progress=progress, principal=principal)
            last = '{"result":' + out.text + "}\n"
        except RoboHarnessError as exc:
            env, status = envelope(exc)
            last = _line({**env, "status": status})
        try:
            await send.send(last)
        except (anyio.ClosedResourceError, anyio.BrokenResourceError):
            pass  # nobody is reading any more (the client went away)
        finally:
            send.close()

    async def lines() -> AsyncIterator[str]:
        # Closing this generator early (the client went away) cancels `work`, and with it the tool.
        async with anyio.create_task_group() as tg:
            tg.start_soon(work)
            tg.start_soon(cancel_on_disconnect, request, tg.cancel_scope)
            async with receive:
                async for item in receive:
                    yield item
            tg.cancel_scope.cancel()  # done: stop the watcher

    return _ClosingStream(lines(), media_type=NDJSON, headers={"Cache-Control": "no-store"})


async def cancel_on_disconnect(request: Request, scope: anyio.CancelScope, every_s: float = 0.2) -> None:
    """Cancel ``scope`` once the HTTP client has gone away. Servers that drop writes to a departed client
    silently (uvicorn) never fail the response, so the connection is polled."""
    while not await request.is_disconnected():
        await anyio.sleep(every_s)
    scope.cancel()


def _line(item: dict[str, Any]) -> str:
    return json.dumps(item, separators=(",", ":")) + "\n"


class _ClosingStream(StreamingResponse):
    """A StreamingResponse that closes its generator however the response ends (done, client gone,
    error), which cancels the tool: Starlette stops iterating a departed client's stream without
    closing the generator, which would otherwise happen only at garbage collection."""

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            aclose = getattr(self.body_iterator, "aclose", None)
            if aclose is not None:
                with anyio.CancelScope(shield=True):
                    await aclose()
