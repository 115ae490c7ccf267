"""Progress over the plain HTTP API: a long tool asked with Accept: application/x-ndjson streams its
progress as JSON lines and ends with the result (or the error envelope); hanging up cancels it."""

from __future__ import annotations

import json

import httpx
import pytest

from server.http_app import create_app
from tests.server.helpers import build_test_mcp, fake_settings, live_uvicorn

NDJSON = {"Accept": "application/x-ndjson"}


@pytest.fixture(scope="module")
def base_url(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("http_stream")
    mcp = build_test_mcp(tmp)
    with live_uvicorn(create_app(mcp, fake_settings(tmp))) as url:
        yield url


def _lines(response: httpx.Response) -> list[dict]:
    return [json.loads(line) for line in response.iter_lines() if line.strip()]


def test_a_long_tool_streams_progress_then_its_result(base_url) -> None:
    with httpx.Client(base_url=base_url, timeout=60) as http:
        sid = http.post("/tools/start_session", json={"suite": "fake", "task": 0}).json()["session_id"]
        with http.stream("POST", "/tools/hold_position", json={"session_id": sid, "steps": 40}, headers=NDJSON) as r:
            assert r.status_code == 200 and r.headers["content-type"].startswith("application/x-ndjson")
            lines = _lines(r)
        progress = [line["progress"] for line in lines[:-1]]
        assert progress == [float(i) for i in range(2, 41, 2)] and all(line["total"] == 40 for line in lines[:-1])
        assert lines[-1]["result"]["steps_taken"] == 40
        plain = http.post("/tools/hold_position", json={"session_id": sid, "steps": 4})  # no Accept: one JSON body
        assert plain.status_code == 200 and plain.json()["steps_taken"] == 4
        http.post("/tools/end_session", json={"session_id": sid})


def test_an_error_is_the_last_line_with_its_envelope(base_url) -> None:
    with httpx.Client(base_url=base_url, timeout=60) as http:
        with http.stream("POST", "/tools/hold_position", json={"session_id": "nope", "steps": 4}, headers=NDJSON) as r:
            lines = _lines(r)
    assert len(lines) == 1 and lines[0]["error"]["code"] == "not_found" and lines[0]["status"] == 404


def test_hanging_up_a_stream_cancels_the_tool(base_url) -> None:
    with httpx.Client(base_url=base_url, timeout=60) as http:
        sid = http.post("/tools/start_session", json={"suite": "fake", "task": 0}).json()["session_id"]
        with http.stream("POST", "/tools/hold_position", json={"session_id": sid, "steps": 5000},
                         headers=NDJSON) as r:
            first = json.loads(next(r.iter_lines()))
            assert first["progress"] > 0
        # The handler notices, stops, and releases the session (bounded wait on its lock).
        status = http.post("/tools/get_goal_status", json={"session_id": sid})
        assert status.status_code == 200 and 0 < status.json()["step"] < 5000
        http.post("/tools/end_session", json={"session_id": sid})


def test_the_openapi_document_describes_the_stream_and_every_line_matches_it(base_url) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    with httpx.Client(base_url=base_url, timeout=60) as http:
        spec = http.get("/openapi.json").json()
        ok = spec["paths"]["/tools/hold_position"]["post"]["responses"]["200"]["content"]
        assert "application/json" in ok  # the plain answer is documented as before
        line_schema = ok["application/x-ndjson"]["schema"]
        assert "application/x-ndjson" not in spec["paths"]["/tools/list_suites"]["post"]["responses"]["200"].get(
            "content", {})  # only long tools stream
        sid = http.post("/tools/start_session", json={"suite": "fake", "task": 0}).json()["session_id"]
        with http.stream("POST", "/tools/hold_position", json={"session_id": sid, "steps": 6}, headers=NDJSON) as r:
            lines = _lines(r)
        with http.stream("POST", "/tools/hold_position", json={"session_id": "nope", "steps": 4}, headers=NDJSON) as r:
            lines += _lines(r)
        http.post("/tools/end_session", json={"session_id": sid})
    kinds = {"result" if "result" in line else "error" if "error" in line else "progress" for line in lines}
    assert kinds == {"progress", "result", "error"}
    for line in lines:
        jsonschema.validate(line, line_schema)  # exactly one branch of the oneOf
