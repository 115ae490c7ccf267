"""One MCP scenario, run over every transport: the behaviour must not depend on how a client connects."""

from __future__ import annotations

import anyio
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
