"""One MCP scenario, run over every transport: the behaviour must not depend on how a client connects."""

from __future__ import annotations

import json
from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import Any, Protocol

import anyio
import httpx
from mcp import Client


def error_of(result) -> dict:
    """The error envelope of an isError result (under _meta; the text carries the same message)."""
    assert result.is_error and result.structured_content is None
    return result.meta["roboharness/error"]


async def list_and_call(client: Client) -> str:
    """List tools (schemas, annotations), start a fake session, observe with an image, read the frame."""
    tools = {t.name: t for t in (await client.list_tools()).tools}
    assert {"list_suites", "start_session", "get_observation", "end_session", "hold_position"} <= set(tools)
    start = tools["start_session"]
    assert start.input_schema["required"] == ["suite", "task"]
    assert start.output_schema is not None and "session_id" in start.output_schema["properties"]
    assert tools["end_session"].annotations.destructive_hint is True
    assert tools["list_suites"].annotations.read_only_hint is True

    suites = await client.call_tool("list_suites", {})
    assert not suites.is_error
    assert "fake" in [s["name"] for s in suites.structured_content["suites"]]

    started = await client.call_tool("start_session", {"suite": "fake", "task": "put_the_cube_on_the_plate",
                                                       "seed": 3})
    assert not started.is_error, started.content
    sid = started.structured_content["session_id"]
    obs = await client.call_tool("get_observation", {"session_id": sid, "cameras": ["agentview"], "image_size": 64})
    assert not obs.is_error, obs.content
    image = obs.structured_content["images"][0]
    assert image["width"] == 64 and len(image["preview_png_base64"]) < 8000
    links = [c for c in obs.content if c.type == "resource_link"]
    assert [str(link.uri) for link in links] == [image["resource"]["uri"]]
    frame = await client.read_resource(image["resource"]["uri"])
    assert frame.contents[0].mime_type == "image/png"
    import base64

    assert base64.b64decode(frame.contents[0].blob)[:8] == b"\x89PNG\r\n\x1a\n"
    return sid


async def bad_inputs_leave_session_intact(client: Client, sid: str) -> None:
    cases = [
        ("start_session", {"task": 0}, "suite", "invalid_input"),  # missing field
        ("start_session", {"suite": "fake", "task": 0, "seed": "three"}, "seed", "invalid_input"),  # wrong type
        ("get_observation", {"session_id": sid, "image_size": 100000}, "image_size", "invalid_input"),  # range
        ("start_session", {"suite": "fake", "task": 0, "perturbation": {"category": "lighting", "severity": 2}},
         "perturbation.severity", "invalid_input"),
        ("get_goal_status", {"session_id": "no-such-session"}, "session_id", "not_found"),
        ("list_tasks", {"suite": "libero_gaol"}, "suite", "not_found"),
    ]
    for name, args, field, code in cases:
        r = await client.call_tool(name, args)
        assert r.is_error, (name, args)
        err = error_of(r)
        assert (err["code"], err.get("field")) == (code, field), err
        assert field in r.content[0].text
    unknown = await client.call_tool("start_sesion", {})
    assert unknown.is_error and error_of(unknown)["code"] == "not_found"
    assert "start_session" in error_of(unknown)["details"]["suggestions"]
    status = await client.call_tool("get_goal_status", {"session_id": sid})
    assert not status.is_error and status.structured_content["session_id"] == sid


async def progress_then_cancel(client: Client, sid: str) -> None:
    """Progress notifications arrive; cancelling stops the handler early and frees the session."""
    seen: list[float] = []
    done = await client.call_tool("hold_position", {"session_id": sid, "steps": 40},
                                  progress_callback=lambda p, t, m: _record(seen, p))
    assert not done.is_error and done.structured_content["steps_taken"] == 40
    assert seen == [float(i) for i in range(2, 41, 2)]

    first = anyio.Event()

    async def on_progress(p: float, t: float | None, m: str | None) -> None:
        first.set()

    before = (await client.call_tool("get_goal_status", {"session_id": sid})).structured_content["step"]
    async with anyio.create_task_group() as tg:
        scope = anyio.CancelScope()

        async def long_call() -> None:
            with scope:
                await client.call_tool("hold_position", {"session_id": sid, "steps": 5000},
                                       progress_callback=on_progress)
                raise AssertionError("the call finished although it was cancelled")

        tg.start_soon(long_call)
        with anyio.fail_after(30):
            await first.wait()
        scope.cancel()
    # The server keeps serving; the session is usable again (the cancelled handler released its lock).
    with anyio.fail_after(30):
        after = (await client.call_tool("get_goal_status", {"session_id": sid})).structured_content["step"]
    assert 0 < after - before < 5000


async def _record(seen: list[float], p: float) -> None:
    seen.append(p)


# ---- one table, every transport ------------------------------------------------------------------
# The same calls through in-process MCP, the plain HTTP API and its NDJSON stream (tests/server/
# test_pipeline.py): each transport is a driver that turns a call into an Outcome, so a row of the
# table cannot pass on one transport and fail on another without the test saying which.

SID = "<session>"  # replaced by the live session's id in a row's arguments
HTTP_STATUS = {"invalid_input": 422, "not_found": 404, "invalid_state": 409, "capacity_exceeded": 429,
               "internal": 500, "cancelled": 499}


@dataclass
class Outcome:
    ok: bool
    data: dict[str, Any] | None = None
    code: str | None = None
    field: str | None = None
    message: str = ""
    status: int | None = None  # the HTTP status (None over MCP)
    progress: list[float] = dc_field(default_factory=list)


class Driver(Protocol):
    name: str

    async def call(self, tool: str, arguments: dict[str, Any]) -> Outcome: ...

    async def status(self, sid: str) -> dict[str, Any]: ...


class McpDriver:
    """An MCP client session (in-process, or any other the caller opened)."""

    def __init__(self, client: Client, name: str = "mcp"):
        self.client, self.name = client, name

    async def call(self, tool: str, arguments: dict[str, Any]) -> Outcome:
        seen: list[float] = []

        async def on_progress(p: float, t: float | None, m: str | None) -> None:
            seen.append(p)

        r = await self.client.call_tool(tool, arguments, progress_callback=on_progress)
        if r.is_error:
            err = error_of(r)
            assert err["message"] in r.content[0].text
            return Outcome(False, None, err["code"], err.get("field"), err["message"], None, seen)
        return Outcome(True, r.structured_content, progress=seen)

    async def status(self, sid: str) -> dict[str, Any]:
        got = await self.client.read_resource(f"roboharness://sessions/{sid}/status")
        return json.loads(got.contents[0].text)


class HttpDriver:
    """``POST /tools/{name}``; with ``stream`` the request asks for NDJSON progress lines."""

    def __init__(self, http: httpx.AsyncClient, stream: bool = False):
        self.http, self.stream = http, stream
        self.name = "http-stream" if stream else "http"

    async def call(self, tool: str, arguments: dict[str, Any]) -> Outcome:
        headers = {"accept": "application/x-ndjson"} if self.stream else {}
        async with self.http.stream("POST", f"/tools/{tool}", json=arguments, headers=headers) as r:
            if not r.headers.get("content-type", "").startswith("application/x-ndjson"):
                await r.aread()
                return _http_outcome(r.status_code, r.json(), [])
            lines = [json.loads(line) async for line in r.aiter_lines() if line.strip()]
        assert r.status_code == 200 and lines, (tool, r.status_code, lines)
        progress = [line["progress"] for line in lines[:-1]]
        last = lines[-1]
        return _http_outcome(last.get("status", 200), last.get("result", last), progress)

    async def status(self, sid: str) -> dict[str, Any]:
        r = await self.http.get("/resources", params={"uri": f"roboharness://sessions/{sid}/status"})
        return r.json()


def _http_outcome(status: int, body: dict[str, Any], progress: list[float]) -> Outcome:
    assert "Traceback" not in json.dumps(body)
    if "error" in body and status >= 400:
        err = body["error"]
        return Outcome(False, None, err["code"], err.get("field"), err["message"], status, progress)
    return Outcome(True, body, status=status, progress=progress)


# (tool, arguments, expected error code, expected field). Handler-raised errors of long tools are the
# rows that once read `internal` over plain HTTP (a task group wrapped them in an ExceptionGroup).
ERROR_ROWS: tuple[tuple[str, dict[str, Any], str, str | None], ...] = (
    ("start_session", {"task": 0}, "invalid_input", "suite"),
    ("start_session", {"suite": "fake", "task": 0, "seed": "three"}, "invalid_input", "seed"),
    ("start_session", {"suite": "fake", "task": 0, "perturbation": {"category": "lighting", "severity": 2}},
     "invalid_input", "perturbation.severity"),
    ("get_observation", {"session_id": SID, "image_size": 100000}, "invalid_input", "image_size"),
    ("get_goal_status", {"session_id": "no-such-session"}, "not_found", "session_id"),
    ("list_tasks", {"suite": "libero_gaol"}, "not_found", "suite"),
    ("start_sesion", {}, "not_found", "name"),
    ("hold_position", {"session_id": "nope", "steps": 5}, "not_found", "session_id"),
    ("hold_position", {"session_id": SID, "steps": 0}, "invalid_input", "steps"),
    ("run_policy", {"session_id": SID, "policy": "no_such_policy",
                    "subtask": {"skill": "pick_place_on", "obj": "cube_1", "target": "plate_1"}},
     "not_found", "policy"),
    ("execute_bridge", {"session_id": SID, "bridge_id": "br-none"}, "not_found", "bridge_id"),
    ("tune_parameter", {"name": "no.such.parameter", "direction": "increase", "reason": "a test",
                        "validation": {"suite": "fake", "task": "lift_the_cube", "policy": "tamp",
                                       "subtask": {"skill": "open", "obj": "x"}}},
     "not_found", "name"),
    ("adapt_policy", {"policy": "bc_pickplace", "kind": "grasp", "object_type": "bowl", "reason": "a test",
                      "validation": {"suite": "fake", "task": "lift_the_cube", "policy": "tamp",
                                     "subtask": {"skill": "open", "obj": "x"}}},
     "invalid_input", "policy"),
    ("propose_routing_rule", {"rule": {"id": "r"}, "reason": "a test",
                              "validation": {"suite": "fake", "task": "lift_the_cube", "policy": "tamp",
                                             "subtask": {"skill": "open", "obj": "x"}}},
     "invalid_input", None),
    ("crash", {}, "internal", None),
    ("wrong_result", {}, "internal", None),
)


def with_session(arguments: dict[str, Any], sid: str) -> dict[str, Any]:
    return {k: (sid if v == SID else v) for k, v in arguments.items()}


async def error_rows(driver: Driver, sid: str) -> None:
    """Every row fails with its code and field, the same HTTP status for the same code, nothing leaks."""
    for tool, arguments, code, field in ERROR_ROWS:
        got = await driver.call(tool, with_session(arguments, sid))
        where = (driver.name, tool, arguments)
        assert not got.ok and got.code == code, (where, got)
        if field is not None:
            assert got.field == field, (where, got)
        if got.status is not None:
            assert got.status == HTTP_STATUS[code], (where, got)
        assert "hunter2" not in got.message and "ZeroDivision" not in got.message, (where, got)


async def progress_rows(driver: Driver, sid: str) -> None:
    """A long tool reports progress where the transport carries it, and its result is the same."""
    done = await driver.call("hold_position", {"session_id": sid, "steps": 40})
    assert done.ok and done.data is not None and done.data["steps_taken"] == 40, (driver.name, done)
    if driver.name != "http":  # plain HTTP has no channel for progress
        assert done.progress == [float(i) for i in range(2, 41, 2)], (driver.name, done.progress)


async def cancel_rows(driver: Driver, sid: str) -> None:
    """Abandoning a long call (cancel over MCP, hanging up over HTTP) stops its handler and frees the
    session; the transport reports nothing after it."""
    before = (await driver.call("get_goal_status", {"session_id": sid})).data["step"]  # type: ignore[index]
    async with anyio.create_task_group() as tg:
        scope = anyio.CancelScope()

        async def long_call() -> None:
            with scope:
                await driver.call("hold_position", {"session_id": sid, "steps": 5000})
                raise AssertionError(f"{driver.name}: the call finished although it was abandoned")

        tg.start_soon(long_call)
        with anyio.fail_after(30):  # the handler is running: it holds the session and has stepped
            while not ((s := await driver.status(sid)).get("busy_with") == "hold_position" and s["steps"] > before):
                await anyio.sleep(0.02)
        scope.cancel()
    with anyio.fail_after(30):  # the handler notices at its next check and releases the session
        while (s := await driver.status(sid)).get("busy_with") is not None:
            await anyio.sleep(0.02)
    after = (await driver.call("get_goal_status", {"session_id": sid})).data["step"]  # type: ignore[index]
    assert 0 < after - before < 5000, (driver.name, before, after)
    assert (await driver.status(sid))["steps"] == after


async def busy_rows(driver: Driver, sid: str) -> None:
    """A call on a session another call is using waits busy_wait_s, then is invalid_state (409) naming
    session_id, on every transport; the session serves again once the long call is abandoned."""
    async with anyio.create_task_group() as tg:
        scope = anyio.CancelScope()

        async def long_call() -> None:
            with scope:
                await driver.call("hold_position", {"session_id": sid, "steps": 5000})

        tg.start_soon(long_call)
        with anyio.fail_after(30):
            while (await driver.status(sid)).get("busy_with") != "hold_position":
                await anyio.sleep(0.02)
        for tool, arguments in (("get_goal_status", {"session_id": sid}),
                                ("run_policy", {"session_id": sid, "policy": "tamp",
                                                "subtask": {"skill": "pick_place_on", "obj": "cube_1",
                                                            "target": "plate_1"}})):
            got = await driver.call(tool, arguments)
            assert not got.ok and (got.code, got.field) == ("invalid_state", "session_id"), (driver.name, tool, got)
            if got.status is not None:
                assert got.status == 409, (driver.name, got)
        scope.cancel()
    with anyio.fail_after(30):
        while (await driver.status(sid)).get("busy_with") is not None:
            await anyio.sleep(0.02)
