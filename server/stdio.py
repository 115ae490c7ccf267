"""MCP over stdio without a thread hop per line: the pipes are read and written by the event loop.

Why: the SDK's ``stdio_server()`` wraps stdin and stdout in ``anyio.wrap_file``, so every line read,
every write and every flush is a round trip to a worker thread (a queue hand-off there and a
``call_soon_threadsafe`` wake-up back). On a 2-core machine those wake-ups are a measurable part of a
light tool's ~2 ms round trip, and they cost most when the server process has been idle (cold), which
is how an agent calls it. When stdin and stdout are pipes or sockets (how every MCP client spawns a
server), asyncio reads and writes them directly (non-blocking, with flow control); anything else (a
terminal, a regular file) goes through the SDK's transport unchanged.

The SDK's stdio_server() still does the framing (one JSON-RPC message per line, parse and encode):
this module only supplies the two stream objects it accepts, and (``AnsweringMalformed``) answers a
line that is no JSON-RPC message with the JSON-RPC error the spec asks for, where the SDK would log it
and leave the client waiting. Like the SDK, it claims fds 0 and 1 while
serving — fd 0 reads the null device and fd 1 writes to stderr, so a stray ``print`` or a child
process cannot corrupt the wire — and restores them (blocking again) on exit.
"""

from __future__ import annotations

import asyncio
import os
import stat
import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager, suppress
from typing import Any

import anyio
from mcp.shared.message import SessionMessage
from mcp_types import INVALID_REQUEST, PARSE_ERROR, ErrorData, JSONRPCError
from pydantic import ValidationError

READ_CHUNK = 1 << 16


def pipe_like(fd: int) -> bool:
    """Whether fd is a pipe or a socket: the only kinds asyncio's pipe transports take without a thread
    (a terminal is left alone: making it non-blocking would change it for the shell that shares it)."""
    try:
        mode = os.fstat(fd).st_mode
    except OSError:
        return False
    return stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode)


class LineReader:
    """``async for line in reader``: the lines (str, newline kept) arriving on a pipe, read by the loop.

    No line-length limit (an MCP message may be large); a last line without a newline is still yielded."""

    def __init__(self, reader: asyncio.StreamReader):
        self._reader = reader
        self._buf = bytearray()
        self._scan = 0  # bytes of _buf already known to hold no newline

    def __aiter__(self) -> LineReader:
        return self

    async def __anext__(self) -> str:
        while True:
            i = self._buf.find(b"\n", self._scan)
            if i >= 0:
                line = bytes(self._buf[:i + 1])
                del self._buf[:i + 1]
                self._scan = 0
                return line.decode("utf-8", errors="replace")  # as the SDK's reader decodes
            self._scan = len(self._buf)
            chunk = await self._reader.read(READ_CHUNK)
            if not chunk:
                if self._buf:
                    line = bytes(self._buf)
                    self._buf.clear()
                    self._scan = 0
                    return line.decode("utf-8", errors="replace")
                raise StopAsyncIteration
            self._buf += chunk


class LineWriter:
    """What the SDK's writer calls: ``await write(text)`` then ``await flush()`` (waits until the pipe
    took every byte, so a slow client pushes back instead of growing a buffer)."""

    def __init__(self, writer: asyncio.StreamWriter):
        self._writer = writer

    async def write(self, text: str) -> int:
        data = text.encode("utf-8")
        self._writer.write(data)
        return len(text)

    async def flush(self) -> None:
        await self._writer.drain()


class _Claim:
    """fd diverted while serving (0 -> /dev/null, 1 -> stderr); the wire lives on a private duplicate."""

    def __init__(self, fd: int, divert_to: int):
        import fcntl  # POSIX only, like this whole path (native_stdio_possible says no on Windows)

        self.fd = fd
        self.private = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 3)
        try:
            os.dup2(divert_to, fd)
        except OSError:
            os.close(self.private)
            raise

    def restore(self) -> None:
        with suppress(OSError):
            os.set_blocking(self.private, True)  # the description is shared with whoever had fd before us
        with suppress(OSError):
            os.dup2(self.private, self.fd)


@asynccontextmanager
async def loop_pipes() -> AsyncIterator[tuple[LineReader, LineWriter]]:
    """Claim fds 0 and 1 and serve them from the event loop (call only when both are pipe_like)."""
    loop = asyncio.get_running_loop()
    devnull = os.open(os.devnull, os.O_RDONLY)
    try:
        claim_in = _Claim(0, devnull)
    finally:
        os.close(devnull)
    try:
        claim_out = _Claim(1, 2)
    except OSError:
        claim_in.restore()
        os.close(claim_in.private)
        raise
    # closefd=False: the transports must not close the private fds before the claims are restored.
    rfile = os.fdopen(claim_in.private, "rb", buffering=0, closefd=False)
    wfile = os.fdopen(claim_out.private, "wb", buffering=0, closefd=False)
    reader = asyncio.StreamReader(limit=READ_CHUNK, loop=loop)
    r_transport: Any = None
    w_transport: Any = None
    try:
        r_transport, _ = await loop.connect_read_pipe(lambda: asyncio.StreamReaderProtocol(reader, loop=loop), rfile)
        w_transport, w_protocol = await loop.connect_write_pipe(asyncio.streams.FlowControlMixin, wfile)
        # high=0: flush() returns only once every byte is in the pipe (the SDK's blocking write did the
        # same), so nothing is left in a buffer when the transport closes.
        w_transport.set_write_buffer_limits(high=0)
        writer = asyncio.StreamWriter(w_transport, w_protocol, None, loop)
        yield LineReader(reader), LineWriter(writer)
    finally:
        if r_transport is not None:
            r_transport.close()
        if w_transport is not None:
            # Bytes still buffered here mean the serving was cut short (cancelled mid-write): drop them now
            # rather than let a closing transport write later to a descriptor about to be closed.
            w_transport.abort() if w_transport.get_write_buffer_size() else w_transport.close()
        await asyncio.sleep(0)  # let the transports run their close callbacks (scheduled with call_soon)
        for claim in (claim_out, claim_in):
            claim.restore()
            with suppress(OSError):
                os.close(claim.private)


def native_stdio_possible() -> bool:
    """The loop-driven path needs POSIX, the asyncio backend and pipe/socket stdin and stdout."""
    if sys.platform == "win32":
        return False
    try:
        asyncio.get_running_loop()
    except RuntimeError:  # another async backend (trio)
        return False
    return pipe_like(0) and pipe_like(1)


class AnsweringMalformed:
    """The read side of the stdio transport with every malformed line answered on the write side: a
    line that is not JSON gets -32700 (Parse error, id null), JSON that is no JSON-RPC message gets
    -32600 (Invalid Request, with its id when it has a usable one). Everything else passes through."""

    def __init__(self, inner: Any, write_stream: Any):
        self._inner = inner
        self._write = write_stream

    async def receive(self) -> Any:
        while True:
            item = await self._inner.receive()
            if not isinstance(item, Exception):
                return item
            await self._write.send(SessionMessage(malformed_reply(item)))

    def __aiter__(self) -> AnsweringMalformed:
        return self

    async def __anext__(self) -> Any:
        try:
            return await self.receive()
        except (anyio.EndOfStream, anyio.ClosedResourceError):
            raise StopAsyncIteration from None

    def close(self) -> None:
        self._inner.close()

    async def aclose(self) -> None:
        await self._inner.aclose()

    async def __aenter__(self) -> AnsweringMalformed:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()


def malformed_reply(exc: Exception) -> JSONRPCError:
    errors = exc.errors(include_url=False) if isinstance(exc, ValidationError) else []
    if not errors or any(e["type"] == "json_invalid" for e in errors):
        return JSONRPCError(jsonrpc="2.0", id=None, error=ErrorData(code=PARSE_ERROR, message="Parse error"))
    # Each branch of the message union reports its own errors; one of them carries the whole object.
    whole = [e["input"] for e in errors if isinstance(e.get("input"), dict) and "id" in e["input"]]
    request_id = whole[0]["id"] if whole else None
    if isinstance(request_id, bool) or not isinstance(request_id, int | str):
        request_id = None
    return JSONRPCError(jsonrpc="2.0", id=request_id,
                        error=ErrorData(code=INVALID_REQUEST, message="Invalid Request: not a JSON-RPC 2.0 message"))
