"""Long tools as MCP tasks (io.modelcontextprotocol/tasks) through a real MCP client with the extension,
in-process and over streamable HTTP; the HTTP API's equivalent (Prefer: respond-async, 202 + a job to
poll or cancel); blocking calls for clients without either."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator

import anyio
import httpx
import httpx2
import pytest
from mcp import Client
from mcp.client.streamable_http import streamable_http_client
from mcp.shared.exceptions import MCPError

from server.mcp_app import RoboHarnessMCP
from tests.server.helpers import build_test_mcp, served
from tests.server.tasks_client import TasksClient, cancel_task, get_task, wait_for

ALICE, BOB = "alice-token-0123456789", "bob-token-0123456789ab"
TOKENS = {"tokens": {"alice": ALICE, "bob": BOB}}


@pytest.fixture
def server(tmp_path) -> Iterator[RoboHarnessMCP]:
    srv = build_test_mcp(tmp_path)
    yield srv
    srv.close()
    srv.context.service("sessions").close_all()


async def _session(client: Client, task: int = 0) -> str:
    r = await client.call_tool("start_session", {"suite": "fake", "task": task})
    assert not r.is_error, r.content
    return r.structured_content["session_id"]


def test_a_long_tool_runs_as_a_task_that_the_client_polls_to_its_result(server):
    tasks = TasksClient()

    async def main() -> None:
        with anyio.fail_after(120):
            async with Client(server, extensions=[tasks]) as client:
                assert "io.modelcontextprotocol/tasks" in (client.server_capabilities.extensions or {})
                sid = await _session(client)  # a short tool: answered at once, no task
                assert tasks.handles == []
                done = await client.call_tool("hold_position", {"session_id": sid, "steps": 40})
                assert not done.is_error and done.structured_content["steps_taken"] == 40
                (handle,) = tasks.handles
                assert handle.status == "working" and handle.poll_interval_ms and handle.ttl_ms
                assert tasks.states[-1].status == "completed"
                # the same result a blocking call gives: text and structured content agree
                assert json.loads(done.content[0].text) == done.structured_content
                status = await client.call_tool("get_goal_status", {"session_id": sid})
                assert status.structured_content["step"] == 40

    anyio.run(main)


def test_a_task_is_durable_at_once_cancellable_and_tool_errors_complete_it(server):
    async def main() -> None:
        with anyio.fail_after(120):
            async with Client(server, extensions=[TasksClient()]) as client:
                sid = await _session(client)
                handle = await client.session.call_tool("hold_position", {"session_id": sid, "steps": 5000},
                                                        allow_claimed=True)
                assert handle.result_type == "task"
                assert (await get_task(client.session, handle.task_id)).status == "working"  # resolves at once
                while (await get_task(client.session, handle.task_id)).status_message is None:
                    await anyio.sleep(0.05)  # progress arrives as the status message
                await cancel_task(client.session, handle.task_id)
                state = await wait_for(client.session, handle.task_id)
                assert state.status == "cancelled"
                # the handler stopped and freed the session: a blocking-era call can use it again
                after = await client.call_tool("get_goal_status", {"session_id": sid})
                assert not after.is_error and 0 < after.structured_content["step"] < 5000

                failing = await client.session.call_tool("hold_position", {"session_id": "nope", "steps": 5},
                                                         allow_claimed=True)
                ended = await wait_for(client.session, failing.task_id)
                assert ended.status == "completed" and ended.result["isError"] is True  # a tool error, not "failed"
                assert ended.result["_meta"]["roboharness/error"]["code"] == "not_found"

                bad = await client.call_tool("hold_position", {"session_id": sid, "steps": 0})
                assert bad.is_error and bad.meta["roboharness/error"]["field"] == "steps"  # no task for bad input
                with pytest.raises(MCPError) as unknown:
                    await get_task(client.session, "no-such-task")
                assert unknown.value.error.code == -32602

    anyio.run(main)


def test_without_the_extension_calls_block_and_tasks_methods_are_refused(server):
    async def main() -> None:
        with anyio.fail_after(60):
            async with Client(server) as client:
                sid = await _session(client)
                done = await client.call_tool("hold_position", {"session_id": sid, "steps": 4})
                assert done.structured_content["steps_taken"] == 4  # the blocking answer
                with pytest.raises(MCPError) as refused:
                    await get_task(client.session, "any")
                assert refused.value.error.code == -32021

    anyio.run(main)


@pytest.fixture(scope="module")
def url(tmp_path_factory) -> Iterator[str]:
    with served(tmp_path_factory.mktemp("tasks-http"), **TOKENS) as base:
        yield base


def test_tasks_over_streamable_http_belong_to_their_client(url):
    async def main() -> None:
        with anyio.fail_after(120):
            async with httpx2.AsyncClient(headers={"authorization": f"Bearer {ALICE}"}) as h, \
                    httpx2.AsyncClient(headers={"authorization": f"Bearer {BOB}"}) as g:
                tasks = TasksClient()
                async with Client(streamable_http_client(f"{url}/mcp", http_client=h), extensions=[tasks]) as alice, \
                        Client(streamable_http_client(f"{url}/mcp", http_client=g), extensions=[TasksClient()]) as bob:
                    sid = await _session(alice)
                    handle = await alice.session.call_tool("hold_position", {"session_id": sid, "steps": 300},
                                                           allow_claimed=True)
                    with pytest.raises(MCPError) as theirs:
                        await get_task(bob.session, handle.task_id)
                    assert theirs.value.error.code == -32602
                    with pytest.raises(MCPError):
                        await cancel_task(bob.session, handle.task_id)
                    state = await wait_for(alice.session, handle.task_id)
                    assert state.status == "completed" and state.result["structuredContent"]["steps_taken"] == 300
                    done = await alice.call_tool("hold_position", {"session_id": sid, "steps": 10})
                    assert done.structured_content["steps_taken"] == 10 and len(tasks.handles) == 1

    anyio.run(main)


def _http(token: str, base: str) -> httpx.Client:
    return httpx.Client(base_url=base, timeout=30, headers={"authorization": f"Bearer {token}"})


def _poll(http: httpx.Client, location: str, timeout_s: float = 60) -> dict:
    deadline = time.monotonic() + timeout_s
    while True:
        job = http.get(location).json()
        if job["status"] != "working" or time.monotonic() > deadline:
            return job
        time.sleep(job["poll_interval_ms"] / 1000)


def _until_progress(http: httpx.Client, location: str, timeout_s: float = 60) -> None:
    """Wait until the job has reported progress: on a loaded machine a job may not have started yet."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = http.get(location).json()
        if job["status"] != "working" or (job["progress"] or 0) > 0:
            return
        time.sleep(job["poll_interval_ms"] / 1000)


def test_the_http_api_runs_a_long_tool_as_a_job_to_poll_or_cancel(url):
    async_ = {"prefer": "respond-async"}
    with _http(ALICE, url) as alice, _http(BOB, url) as bob:
        sid = alice.post("/tools/start_session", json={"suite": "fake", "task": 0}).json()["session_id"]
        r = alice.post("/tools/hold_position", json={"session_id": sid, "steps": 40}, headers=async_)
        assert r.status_code == 202 and r.headers["location"] == f"/jobs/{r.json()['job_id']}"
        job = _poll(alice, r.headers["location"])
        assert job["status"] == "completed" and job["result"]["steps_taken"] == 40 and job["error"] is None
        assert bob.get(r.headers["location"]).status_code == 404  # another client's job does not exist

        long = alice.post("/tools/hold_position", json={"session_id": sid, "steps": 5000}, headers=async_)
        _until_progress(alice, long.headers["location"])  # cancelled part way, not before its first step
        assert alice.delete(long.headers["location"]).status_code == 200
        job = _poll(alice, long.headers["location"])
        assert job["status"] == "cancelled"
        assert 40 < alice.post("/tools/get_goal_status", json={"session_id": sid}).json()["step"] < 5040

        failing = alice.post("/tools/hold_position", json={"session_id": "nope", "steps": 5}, headers=async_)
        job = _poll(alice, failing.headers["location"])
        assert job["status"] == "completed" and job["error"]["code"] == "not_found" and job["error_status"] == 404
        bad = alice.post("/tools/hold_position", json={"session_id": sid, "steps": 0}, headers=async_)
        assert bad.status_code == 422 and bad.json()["error"]["field"] == "steps"  # refused now, no job
        short = alice.post("/tools/get_goal_status", json={"session_id": sid}, headers=async_)
        assert short.status_code == 200 and short.json()["session_id"] == sid  # short tools answer at once
        assert alice.get("/jobs/nope").status_code == 404
        alice.post("/tools/end_session", json={"session_id": sid})


def test_initialize_and_discover_agree_on_versions_and_capabilities(url):
    headers = {"accept": "application/json, text/event-stream", "authorization": f"Bearer {ALICE}"}
    with httpx.Client(base_url=url, timeout=30, headers=headers) as http:
        answered = {}
        for version in ("2025-06-18", "2025-11-25", "2026-07-28"):
            r = http.post("/mcp", json={"jsonrpc": "2.0", "id": 1, "method": "initialize", "params": {
                "protocolVersion": version, "capabilities": {}, "clientInfo": {"name": "t", "version": "1"}}})
            events = [
                json.loads(line[5:]) for line in r.text.splitlines() if line.startswith("data:") and line[5:].strip()
            ]
            answered[version] = events[-1]["result"]
        discover = http.post("/mcp", headers={"mcp-protocol-version": "2026-07-28", "mcp-method": "server/discover"},
                             json={"jsonrpc": "2.0", "id": 2, "method": "server/discover", "params": {"_meta": {
                                 "io.modelcontextprotocol/protocolVersion": "2026-07-28",
                                 "io.modelcontextprotocol/clientCapabilities": {}}}}).json()["result"]
    assert answered["2025-06-18"]["protocolVersion"] == "2025-06-18"  # a handshake version is answered as asked
    assert answered["2025-11-25"]["protocolVersion"] == "2025-11-25"
    # 2026-07-28 has no handshake: initialize answers the latest handshake version, which discover lists too
    assert answered["2026-07-28"]["protocolVersion"] == "2025-11-25"
    assert {"2026-07-28", "2025-11-25", "2025-06-18"} <= set(discover["supportedVersions"])
    # the same capabilities, listChanged included; the tasks extension is a 2026-07-28 one (extensions are
    # not in the handshake era's schema, and a handshake-era call is never answered with a task)
    modern = dict(discover["capabilities"])
    assert "io.modelcontextprotocol/tasks" in modern.pop("extensions")
    assert modern == answered["2025-11-25"]["capabilities"]
    assert modern["resources"] == {"listChanged": False, "subscribe": True}
    assert modern["tools"] == modern["prompts"] == {"listChanged": False}


def test_an_sse_stream_starts_with_a_priming_event_and_a_retry(url):
    headers = {"accept": "application/json, text/event-stream", "authorization": f"Bearer {ALICE}"}
    with httpx.Client(base_url=url, timeout=30, headers=headers) as http:
        init = http.post("/mcp", json={"jsonrpc": "2.0", "id": 1, "method": "initialize", "params": {
            "protocolVersion": "2025-11-25", "capabilities": {}, "clientInfo": {"name": "t", "version": "1"}}})
        session = {"mcp-session-id": init.headers["mcp-session-id"], "mcp-protocol-version": "2025-11-25"}
        http.post("/mcp", headers=session, json={"jsonrpc": "2.0", "method": "notifications/initialized"})
        r = http.post("/mcp", headers=session, json={"jsonrpc": "2.0", "id": 2, "method": "tools/list"})
    first = r.text.replace("\r\n", "\n").split("\n\n")[0].splitlines()
    fields = dict(line.split(":", 1) for line in first if ":" in line)
    assert fields.get("id", "").strip() and fields.get("retry", "").strip() == "1000", r.text[:300]
    assert fields.get("data", "").strip() == ""  # priming: an id to resume from, no message
    assert '"tools"' in r.text  # then the answer itself
