"""The HTTP guard's direct path (exact paths such as /mcp served straight after the checks, not through
FastAPI): same checks, 413 for an oversize body, the internal envelope for a crash, never a traceback."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
from starlette.types import Receive, Scope, Send

from server.guard import MCP_PATH, Guard, security_settings
from server.http_app import create_app
from tests.server.helpers import build_test_mcp, fake_settings


async def _crash(scope: Scope, receive: Receive, send: Send) -> None:
    raise ZeroDivisionError("bug while holding hunter2")


async def _echo_length(scope: Scope, receive: Receive, send: Send) -> None:
    size = 0
    while True:
        message = await receive()
        size += len(message.get("body", b""))
        if not message.get("more_body"):
            break
    await send({"type": "http.response.start", "status": 200, "headers": [(b"content-type", b"text/plain")]})
    await send({"type": "http.response.body", "body": str(size).encode()})


async def _fallback(scope: Scope, receive: Receive, send: Send) -> None:
    await send({"type": "http.response.start", "status": 299, "headers": []})
    await send({"type": "http.response.body", "body": b"fallback"})


async def _chunks(*parts: bytes):  # type: ignore[no-untyped-def]
    for p in parts:
        yield p


def _client(direct, tmp_path: Path, **settings) -> httpx.AsyncClient:  # type: ignore[no-untyped-def]
    s = fake_settings(tmp_path, **settings)
    guard = Guard(_fallback, s, security_settings(s, "127.0.0.1"), {"/x": direct})
    return httpx.AsyncClient(transport=httpx.ASGITransport(app=guard), base_url="http://127.0.0.1")


@pytest.mark.anyio
async def test_a_direct_path_crash_is_the_internal_envelope_without_a_trace(tmp_path):
    async with _client(_crash, tmp_path) as http:
        r = await http.post("/x", content=b"{}")
    assert r.status_code == 500 and r.json()["error"]["code"] == "internal"
    assert "hunter2" not in r.text and "ZeroDivision" not in r.text


@pytest.mark.anyio
async def test_a_direct_path_keeps_the_size_limit_the_host_check_and_the_token(tmp_path):
    async with _client(_echo_length, tmp_path, max_request_bytes=2048) as http:
        assert (await http.post("/x", content=b"a" * 2000)).text == "2000"
        # no content-length: the streamed body is counted as it arrives
        big = await http.post("/x", content=_chunks(b"a" * 1500, b"b" * 1500))
        assert big.status_code == 413 and big.json()["error"]["code"] == "request_too_large"
        assert (await http.post("/x", content=b"{}", headers={"host": "evil.example"})).status_code == 421
        assert (await http.post("/y", content=b"{}")).status_code == 299  # other paths: the wrapped app
    async with _client(_echo_length, tmp_path, token="s3cret-token-of-16+") as http:
        assert (await http.post("/x", content=b"{}")).status_code == 401
        ok = await http.post("/x", content=b"{}", headers={"authorization": "Bearer s3cret-token-of-16+"})
        assert ok.status_code == 200


def test_the_app_serves_mcp_on_the_direct_path(tmp_path):
    srv = build_test_mcp(tmp_path)
    try:
        guard = create_app(srv, fake_settings(tmp_path))
        assert isinstance(guard, Guard) and list(guard.direct) == [MCP_PATH]
    finally:
        srv.context.service("sessions").close_all()


@pytest.fixture
def anyio_backend() -> str:
    return "asyncio"
