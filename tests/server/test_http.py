"""The HTTP API and MCP over streamable HTTP, through a live uvicorn on loopback."""

from __future__ import annotations

import subprocess

import anyio
import httpx
import httpx2
import pytest
from mcp import Client
from mcp.client.streamable_http import streamable_http_client

from core.errors import InvalidInput
from server.http_app import create_app
from server.settings import check_bind
from tests.server import scenarios
from tests.server.helpers import ROOT, build_test_mcp, child_env, fake_settings, live_uvicorn, roboharness_exe


@pytest.fixture(scope="module")
def base_url(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("http")
    mcp = build_test_mcp(tmp, max_request_bytes=64 * 1024)
    with live_uvicorn(create_app(mcp, fake_settings(tmp, max_request_bytes=64 * 1024))) as url:
        yield url


@pytest.fixture(scope="module")
def http(base_url):
    with httpx.Client(base_url=base_url, timeout=30) as client:
        yield client


def test_health_tool_listing_and_openapi(http):
    assert http.get("/health").json()["status"] == "ok"
    tools = {t["name"]: t for t in http.get("/tools").json()}
    assert tools["start_session"]["input_schema"]["required"] == ["suite", "task"]
    assert tools["end_session"]["annotations"]["destructiveHint"] is True
    spec = http.get("/openapi.json").json()
    body = spec["paths"]["/tools/start_session"]["post"]["requestBody"]["content"]["application/json"]["schema"]
    assert body["$ref"].endswith("/StartSessionInput")
    assert "Start an episode" in spec["paths"]["/tools/start_session"]["post"]["description"]
    assert "swagger" in http.get("/docs").text.lower()


def test_rest_session_round_trip_and_bad_inputs(http):
    r = http.post("/tools/start_session", json={"suite": "fake", "task": "lift_the_cube", "seed": 1})
    assert r.status_code == 200, r.text
    sid = r.json()["session_id"]
    obs = http.post("/tools/get_observation", json={"session_id": sid, "cameras": ["wrist"], "image_size": 32})
    uri = obs.json()["images"][0]["resource"]["uri"]
    frame = http.get("/resources", params={"uri": uri})
    assert frame.headers["content-type"] == "image/png" and frame.content[:4] == b"\x89PNG"
    served = http.get("/openapi.json").json()["paths"]["/resources"]["get"]["responses"]["200"]["content"]
    assert "image/png" in served and "text/markdown" in served and "application/json" in served
    card = http.get("/resources", params={"uri": "roboharness://cards/tamp"})
    assert card.status_code == 200 and card.headers["content-type"].split(";")[0] in served
    assert http.post("/tools/list_suites").status_code == 200  # no body needed when nothing is required

    cases = [
        ("start_session", {"task": 0}, 422, "invalid_input", "suite"),
        ("start_session", {"suite": "fake", "task": 0, "seed": "x"}, 422, "invalid_input", "seed"),
        ("get_observation", {"session_id": sid, "image_size": 5}, 422, "invalid_input", "image_size"),
        ("get_goal_status", {"session_id": "nope"}, 404, "not_found", "session_id"),
        ("list_tasks", {"suite": "libero_gaol"}, 404, "not_found", "suite"),
    ]
    for name, body, status, code, field in cases:
        r = http.post(f"/tools/{name}", json=body)
        err = r.json()["error"]
        assert (r.status_code, err["code"], err.get("field")) == (status, code, field), r.text
        assert "Traceback" not in r.text
    unknown = http.post("/tools/start_sesion", json={})
    assert unknown.status_code == 404 and "start_session" in unknown.json()["error"]["details"]["suggestions"]
    broken = http.post("/tools/start_session", content=b"{not json", headers={"content-type": "application/json"})
    assert broken.status_code == 422 and broken.json()["error"]["code"] == "invalid_input"
    huge = http.post("/tools/start_session", json={"suite": "fake", "task": 0, "instruction": "x" * 100_000})
    assert huge.status_code == 413 and huge.json()["error"]["code"] == "request_too_large"
    huge_mcp = http.post("/mcp", content=b"[" + b" " * 100_000 + b"]", headers={"content-type": "application/json"})
    assert huge_mcp.status_code == 413
    assert http.post("/tools/get_goal_status", json={"session_id": sid}).status_code == 200  # still alive
    assert http.post("/tools/end_session", json={"session_id": sid}).json()["session_id"] == sid


def test_dns_rebinding_protection_on_api_and_mcp(http):
    for path in ("/tools", "/mcp"):
        assert http.get(path, headers={"host": "evil.example:80"}).status_code == 421
        assert http.get(path, headers={"origin": "http://evil.example"}).status_code == 403


def test_mcp_over_streamable_http(base_url):
    async def main() -> None:
        with anyio.fail_after(120):
            async with Client(f"{base_url}/mcp") as client:
                sid = await scenarios.list_and_call(client)
                await scenarios.bad_inputs_leave_session_intact(client, sid)
                await scenarios.progress_then_cancel(client, sid)
                assert not (await client.call_tool("end_session", {"session_id": sid})).is_error

    anyio.run(main)


def test_bearer_token_guards_api_and_mcp(tmp_path):
    settings = fake_settings(tmp_path, token="s3cret-token-0123456789")
    mcp = build_test_mcp(tmp_path, token="s3cret-token-0123456789")
    with live_uvicorn(create_app(mcp, settings)) as url:
        assert httpx.get(f"{url}/health").status_code == 200
        assert httpx.get(f"{url}/tools").status_code == 401
        assert httpx.get(f"{url}/tools", headers={"authorization": "Bearer wrong"}).status_code == 401
        assert httpx.post(f"{url}/mcp", json={}).status_code == 401
        ok = httpx.get(f"{url}/tools", headers={"authorization": "Bearer s3cret-token-0123456789"})
        assert ok.status_code == 200

        async def main() -> None:
            with anyio.fail_after(60):
                async with httpx2.AsyncClient(headers={"authorization": "Bearer s3cret-token-0123456789"}) as h:
                    async with Client(streamable_http_client(f"{url}/mcp", http_client=h)) as client:
                        r = await client.call_tool("list_tasks", {"suite": "fake"})
                        assert r.structured_content["total"] == 2

        anyio.run(main)


def test_non_loopback_bind_requires_a_token(tmp_path):
    with pytest.raises(InvalidInput, match="ROBOHARNESS_TOKEN"):
        check_bind(fake_settings(tmp_path), "0.0.0.0")
    check_bind(fake_settings(tmp_path, token="t" * 16), "0.0.0.0")
    check_bind(fake_settings(tmp_path), "::1")
    proc = subprocess.run([roboharness_exe(), "serve", "--http", "--host", "0.0.0.0", "--port", "1"],
                          env=child_env(tmp_path), cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "ROBOHARNESS_TOKEN" in proc.stderr


def test_a_long_rest_call_stops_when_its_client_goes_away(http, base_url):
    sid = http.post("/tools/start_session", json={"suite": "fake", "task": 0}).json()["session_id"]
    with pytest.raises(httpx.ReadTimeout):
        httpx.post(f"{base_url}/tools/hold_position", json={"session_id": sid, "steps": 5000}, timeout=0.5)
    # The handler notices the disconnect, stops, and releases the session (bounded wait on its lock).
    status = http.post("/tools/get_goal_status", json={"session_id": sid})
    assert status.status_code == 200 and 0 < status.json()["step"] < 5000
    http.post("/tools/end_session", json={"session_id": sid})
