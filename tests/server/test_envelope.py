"""Every HTTP answer is in the documented envelope, whatever the mistake: a body that is not JSON, a body
over the limit sent in chunks, an unknown route or method, numbers out of range, coercions that once
slipped through — and the OpenAPI document says so for every route."""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Iterator

import anyio
import httpx
import pytest
from mcp import Client

from core.errors import InvalidInput
from server.http_app import create_app
from server.settings import load_settings
from tests.server.helpers import ROOT, build_test_mcp, child_env, fake_settings, live_uvicorn, roboharness_exe

LIMIT = 64 * 1024


@pytest.fixture(scope="module")
def http(tmp_path_factory) -> Iterator[httpx.Client]:
    tmp = tmp_path_factory.mktemp("envelope")
    mcp = build_test_mcp(tmp, max_request_bytes=LIMIT)
    with live_uvicorn(create_app(mcp, fake_settings(tmp, max_request_bytes=LIMIT))) as url:
        with httpx.Client(base_url=url, timeout=30) as client:
            yield client


def _error(r: httpx.Response, status: int, code: str, field: str | None = None) -> dict:
    assert r.status_code == status, r.text
    err = r.json()["error"]
    assert err["code"] == code and (field is None or err.get("field") == field), err
    assert set(r.json()) == {"error"} and {"code", "message"} <= set(err) <= {"code", "message", "field", "details"}
    return err


def test_bodies_that_are_not_json_or_too_large_get_the_envelope(http):
    _error(http.post("/tools/start_session", content=b"{not json", headers={"content-type": "application/json"}),
           422, "invalid_input", "(root)")
    _error(http.post("/tools/start_session", content=b"[1, 2]", headers={"content-type": "application/json"}),
           422, "invalid_input", "(root)")
    _error(http.post("/tools/start_session", content=b"suite=fake", headers={"content-type": "text/plain"}),
           422, "invalid_input", "(root)")

    def chunks() -> Iterator[bytes]:  # no content-length: the guard counts the body as it arrives
        yield b'{"suite": "fake", "task": 0, "instruction": "'
        for _ in range(LIMIT // 4096 + 2):
            yield b"x" * 4096
        yield b'"}'

    _error(http.post("/tools/start_session", content=chunks(), headers={"content-type": "application/json"}),
           413, "request_too_large")
    assert http.get("/health").json()["status"] == "ok"


def _raw(base_url: str, request: bytes) -> tuple[int, dict[str, str], bytes]:
    """Send bytes no HTTP client library would send; (status, headers, body) of the answer."""
    host, port = str(base_url).removeprefix("http://").rstrip("/").split(":")
    with socket.create_connection((host, int(port)), timeout=30) as sock:
        sock.sendall(request)
        data = b""
        while chunk := sock.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    status_line, *lines = head.decode("latin-1").split("\r\n")
    headers = {k.strip().lower(): v.strip() for k, v in (line.split(":", 1) for line in lines)}
    return int(status_line.split()[1]), headers, body


@pytest.mark.parametrize("request_bytes", [
    b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nPrefer: a\x00b\r\n\r\n",  # a control character in a header value
    b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nno colon here\r\n\r\n",
    b"GET /h\xe9alth HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",  # a raw non-ASCII byte in the target
], ids=["control-char", "no-colon", "raw-byte-in-target"])
def test_requests_the_http_parser_refuses_get_the_envelope_and_the_reason(http, request_bytes):
    status, headers, body = _raw(http.base_url, request_bytes)
    assert status == 400 and headers["content-type"] == "application/json", (status, headers, body)
    err = json.loads(body)["error"]
    assert err["code"] == "malformed_request" and err["message"].startswith("the HTTP request could not be parsed: ")
    assert len(err["message"]) > len("the HTTP request could not be parsed: ")
    assert http.get("/health").json()["status"] == "ok"


def test_unknown_routes_and_methods_get_the_envelope(http):
    _error(http.get("/no/such/route"), 404, "not_found")
    _error(http.get("/tools/list_suites"), 405, "method_not_allowed")
    _error(http.get("/resources"), 422, "invalid_input", "uri")


@pytest.mark.parametrize("tool,args,field", [
    ("start_session", {"suite": "fake", "task": True}, "task"),  # once started task 1
    ("start_session", {"suite": "fake", "task": 0, "seed": "3"}, "seed"),  # no string-to-number coercion
    ("start_session", {"suite": "fake", "task": 0, "seed": 2 ** 70}, "seed"),
    ("get_trajectory_window", {"node_id": 2 ** 70}, "node_id"),  # once a 500 from SQLite
    ("get_trajectory_window", {"node_id": 1.5}, "node_id"),
    ("rollback_change", {"change_id": 2 ** 40, "reason": "a test"}, "change_id"),
])
def test_out_of_range_and_coerced_values_are_field_errors(http, tool, args, field):
    _error(http.post(f"/tools/{tool}", json=args), 422, "invalid_input", field)


def test_an_unknown_change_is_not_found(http):
    _error(http.post("/tools/rollback_change", json={"change_id": 999, "reason": "no such change"}),
           404, "not_found", "change_id")


def test_the_openapi_document_describes_every_error_status_with_the_envelope(http):
    spec = http.get("/openapi.json").json()
    assert "HTTPValidationError" not in spec["components"]["schemas"]
    envelope = {"$ref": "#/components/schemas/ErrorEnvelope"}
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            statuses = {s for s in op["responses"] if not s.startswith("2")}
            assert statuses, (path, method)
            for status in statuses:
                assert op["responses"][status]["content"]["application/json"]["schema"] == envelope, (path, status)
            if path.startswith("/tools/"):
                assert {"404", "409", "413", "422", "429", "500"} <= statuses, (path, statuses)


def test_rebinding_checks_match_a_port_not_a_prefix(http):
    _error(http.get("/tools", headers={"origin": "http://127.0.0.1:8000.evil.example"}), 403, "invalid_origin")
    _error(http.get("/tools", headers={"origin": "http://localhost:1@evil.example"}), 403, "invalid_origin")
    _error(http.get("/tools", headers={"host": "127.0.0.1:80.evil.example"}), 421, "invalid_host")
    assert http.get("/tools", headers={"origin": "http://127.0.0.1:8000"}).status_code == 200


def test_a_blank_or_padded_token_is_refused_at_start_up(tmp_path, monkeypatch):
    for token in ("   ", " padded-token-0123456789 ", "short"):
        monkeypatch.setenv("ROBOHARNESS_TOKEN", token)
        with pytest.raises(InvalidInput) as exc:
            load_settings()
        assert exc.value.field == "ROBOHARNESS_TOKEN"
    env = {**child_env(tmp_path), "ROBOHARNESS_TOKEN": " \t "}
    import subprocess

    proc = subprocess.run([roboharness_exe(), "serve", "--http", "--host", "0.0.0.0", "--port", "1"], env=env,
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "ROBOHARNESS_TOKEN" in proc.stderr and "Traceback" not in proc.stderr


def test_mcp_arguments_are_capped_like_an_http_body(tmp_path):
    """Over stdio or in-process no HTTP limit applies: a 1 MB instruction once took 10 s to embed."""
    server = build_test_mcp(tmp_path)

    async def main() -> float:
        async with Client(server) as client:
            t0 = time.perf_counter()
            r = await client.call_tool("check_semantic_context", {"instruction": "x" * 1_000_000})
            took = time.perf_counter() - t0
            assert r.is_error and r.meta["roboharness/error"]["code"] == "invalid_input"
            assert r.meta["roboharness/error"]["field"] == "(root)"
            return took

    try:
        assert anyio.run(main) < 5
    finally:
        server.context.service("sessions").close_all()
