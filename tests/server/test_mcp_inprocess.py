"""MCP end to end through the SDK Client connected in-process (no socket) to the real server object."""

from __future__ import annotations

import json

import anyio
import jsonschema
import pytest
from mcp import Client
from mcp.shared.exceptions import MCPError

from core.errors import ERROR_CODES
from server.errors import ERROR_SCHEMA_META_KEY
from tests.server import scenarios
from tests.server.helpers import build_test_mcp
from tests.server.scenarios import error_of


@pytest.fixture
def server(tmp_path):
    srv = build_test_mcp(tmp_path)
    yield srv
    srv.context.service("sessions").close_all()


def test_tools_resources_progress_and_cancel_in_process(server):
    async def main() -> None:
        async with Client(server) as client:
            sid = await scenarios.list_and_call(client)
            await scenarios.bad_inputs_leave_session_intact(client, sid)
            await scenarios.progress_then_cancel(client, sid)
            ended = await client.call_tool("end_session", {"session_id": sid})
            assert not ended.is_error
            again = await client.call_tool("end_session", {"session_id": sid})
            assert error_of(again)["code"] == "not_found"

    anyio.run(main)


def test_capacity_is_a_clear_tool_error(server):
    async def main() -> None:
        async with Client(server) as client:
            ids = []
            for seed in (0, 1):
                r = await client.call_tool("start_session", {"suite": "fake", "task": 0, "seed": seed})
                ids.append(r.structured_content["session_id"])
            full = await client.call_tool("start_session", {"suite": "fake", "task": 0})
            err = error_of(full)
            assert full.is_error and err["code"] == "capacity_exceeded"
            assert "2 of 2" in err["message"] and all(i in err["message"] for i in ids)
            for sid in ids:  # the live sessions are untouched
                assert not (await client.call_tool("get_goal_status", {"session_id": sid})).is_error

    anyio.run(main)


def test_cards_prompts_templates_and_status_resources(server):
    async def main() -> None:
        async with Client(server) as client:
            prompts = (await client.list_prompts()).prompts
            assert [p.name for p in prompts] == ["tool_use_guide"]
            got = await client.get_prompt("tool_use_guide", {"task": "put the cube on the plate"})
            assert "list_suites" in got.messages[0].content.text
            assert got.messages[0].content.text.rstrip().endswith("put the cube on the plate")
            with pytest.raises(MCPError):
                await client.get_prompt("no_such_prompt")
            templates = {t.uri_template for t in (await client.list_resource_templates()).resource_templates}
            assert "roboharness://sessions/{session_id}/status" in templates
            r = await client.call_tool("start_session", {"suite": "fake", "task": 1})
            uri = r.structured_content["status_resource"]
            listed = {str(res.uri) for res in (await client.list_resources()).resources}
            assert uri in listed
            status = json.loads((await client.read_resource(uri)).contents[0].text)
            assert status["live"] and status["task"] == "lift_the_cube"
            with pytest.raises(MCPError) as err:
                await client.read_resource("roboharness://sessions/nope/frames/1.png")
            assert err.value.error.code == -32002

    anyio.run(main)


def test_completion_of_suites_tasks_and_sessions(server):
    from mcp_types import ResourceTemplateReference

    async def main() -> None:
        async with Client(server) as client:
            ref = ResourceTemplateReference(type="ref/resource", uri="roboharness://sessions/{session_id}/status")
            r = await client.call_tool("start_session", {"suite": "fake", "task": 0})
            sid = r.structured_content["session_id"]
            got = await client.complete(ref, {"name": "session_id", "value": sid[:3]})
            assert sid in got.completion.values
            tasks = await client.complete(ref, {"name": "task", "value": "lift"}, context_arguments={"suite": "fake"})
            assert tasks.completion.values == ["lift_the_cube"]

    anyio.run(main)


def test_subscribers_hear_about_session_status_changes(server):
    async def main() -> None:
        async with Client(server) as client:
            r = await client.call_tool("start_session", {"suite": "fake", "task": 0})
            sid, uri = r.structured_content["session_id"], r.structured_content["status_resource"]
            async with client.listen(resource_subscriptions=[uri]) as sub:
                await client.call_tool("hold_position", {"session_id": sid, "steps": 3})
                with anyio.fail_after(10):
                    event = await sub.__anext__()
                assert getattr(event, "uri", None) == uri

    anyio.run(main)


def test_listed_schemas_are_self_contained():
    from server.mcp_app import inline_refs

    schema = {"type": "object", "properties": {"p": {"$ref": "#/$defs/P", "description": "outer"}},
              "$defs": {"P": {"type": "object", "properties": {"x": {"type": "integer"}}}}}
    flat = inline_refs(schema)
    assert flat == {"type": "object", "properties": {"p": {"type": "object", "description": "outer",
                                                           "properties": {"x": {"type": "integer"}}}}}
    recursive = {"$ref": "#/$defs/N", "$defs": {"N": {"type": "object", "properties": {"next": {"$ref": "#/$defs/N"}}}}}
    kept = inline_refs(recursive)
    assert kept["properties"]["next"] == {"$ref": "#/$defs/N"} and "N" in kept["$defs"]


def test_every_listed_tool_carries_the_error_schema_and_error_envelopes_conform_to_it(server):
    async def main() -> None:
        async with Client(server) as client:
            tools = {t.name: t for t in (await client.list_tools()).tools}
            schemas = {name: (t.meta or {}).get(ERROR_SCHEMA_META_KEY) for name, t in tools.items()}
            assert all(schemas.values()), [name for name, s in schemas.items() if not s]
            for schema in schemas.values():
                assert tuple(schema["properties"]["code"]["enum"]) == ERROR_CODES
                assert schema["required"] == ["code", "message"]
            bad = {"start_session": {"suite": "fake", "task": 0, "seed": "three"},  # invalid_input
                   "get_goal_status": {"session_id": "no-such-session"},  # not_found
                   "rollback_change": {"change_id": 999, "reason": "no such change"}}  # invalid_input
            for name, args in bad.items():
                envelope = error_of(await client.call_tool(name, args))
                jsonschema.validate(envelope, schemas[name])
            with pytest.raises(jsonschema.ValidationError, match="'not_a_code' is not one of"):
                jsonschema.validate({"code": "not_a_code", "message": "m"}, schemas["start_session"])

    anyio.run(main)
