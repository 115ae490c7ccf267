"""`roboharness bench fuzz`'s counter: every response counted by status, every 5xx and every error body
outside the documented envelope caught with the request that produced it (the figures of the bench)."""

from __future__ import annotations

import json

import anyio
import httpx

from lab.bench.fuzz import CountingApp, is_envelope
from server.http_app import create_app
from tests.server.helpers import fake_only_mcp, fake_settings, live_uvicorn


def test_the_counter_counts_every_status_and_checks_each_error_against_the_envelope(tmp_path):
    app = CountingApp(create_app(fake_only_mcp(tmp_path), fake_settings(tmp_path)))
    with live_uvicorn(app) as base, httpx.Client(base_url=base, timeout=60) as http:
        assert http.get("/health").status_code == 200
        unknown = http.post("/tools/hold_position", json={"session_id": "nope", "steps": 5})
        bad = http.post("/tools/get_policy_card", json={"name": 5})
        not_json = http.post("/tools/list_suites", content=b"{not json", headers={"content-type": "application/json"})
    assert unknown.status_code == 404 and bad.status_code == 422 and not_json.status_code == 422
    stats = app.snapshot()
    assert stats == {**stats, "requests": 4, "status": {"200": 1, "404": 1, "422": 2},
                     "server_errors": 0, "not_envelope": 0, "examples": []}


def _answering(status: int, body: bytes):
    async def inner(scope, receive, send):
        await receive()
        await send({"type": "http.response.start", "status": status, "headers": []})
        await send({"type": "http.response.body", "body": body})
    return inner


def _call(app: CountingApp, path: str, body: bytes) -> None:
    scope = {"type": "http", "method": "POST", "path": path, "query_string": b"a=1"}

    async def receive():
        return {"type": "http.request", "body": body, "more_body": False}

    async def send(message):
        pass

    anyio.run(app, scope, receive, send)


def test_a_server_error_and_a_bare_error_body_are_counted_with_the_request_that_made_them():
    crash = CountingApp(_answering(500, b'{"error": {"code": "internal", "message": "boom"}}'))
    _call(crash, "/tools/x", b'{"steps": 1}')
    bare = CountingApp(_answering(400, b'{"detail": "There was an error parsing the body"}'))
    _call(bare, "/tools/y", b"{")
    mcp = CountingApp(_answering(400, b'{"jsonrpc": "2.0", "error": {"code": -32700, "message": "parse"}}'))
    _call(mcp, "/mcp", b"{")  # MCP answers errors in JSON-RPC, not the HTTP API's envelope
    assert crash.snapshot()["server_errors"] == 1 and crash.snapshot()["not_envelope"] == 0
    assert crash.snapshot()["examples"] == [{"method": "POST", "path": "/tools/x", "query": "a=1",
                                             "request": '{"steps": 1}', "status": 500,
                                             "body": '{"error": {"code": "internal", "message": "boom"}}'}]
    assert bare.snapshot()["not_envelope"] == 1 and bare.snapshot()["examples"][0]["request"] == "{"
    assert mcp.snapshot() == {**mcp.snapshot(), "requests": 1, "not_envelope": 0, "examples": []}


def test_the_envelope_is_error_with_code_and_message_and_only_field_and_details_besides():
    ok = {"error": {"code": "not_found", "message": "m", "field": "name", "details": {}}}
    assert is_envelope(json.dumps(ok).encode())
    assert not is_envelope(json.dumps({**ok, "extra": 1}).encode())
    assert not is_envelope(json.dumps({"error": {"code": "x", "message": "m", "trace": "…"}}).encode())
    assert not is_envelope(json.dumps({"error": {"code": 3, "message": "m"}}).encode())
    assert not is_envelope(b"Internal Server Error")
    assert not is_envelope(b"[]")
