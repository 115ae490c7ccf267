"""Every tool lists the schema of its error envelope (``_meta["roboharness/errorSchema"]``), with the
exception tree's codes as an enum, and the envelopes the server sends conform to it."""

from __future__ import annotations

import anyio
import jsonschema
import pytest
from mcp import Client

from core.errors import ERROR_CODES
from server.errors import ERROR_SCHEMA_META_KEY
from tests.server.helpers import build_test_mcp
from tests.server.scenarios import error_of


@pytest.fixture
def server(tmp_path):
    srv = build_test_mcp(tmp_path)
    yield srv
    srv.context.service("sessions").close_all()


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
                   "rollback_change": {"change_id": 999, "reason": "no such change"}}  # invalid_input (no change)
            for name, args in bad.items():
                envelope = error_of(await client.call_tool(name, args))
                jsonschema.validate(envelope, schemas[name])
            with pytest.raises(jsonschema.ValidationError, match="'not_a_code' is not one of"):
                jsonschema.validate({"code": "not_a_code", "message": "m"}, schemas["start_session"])

    anyio.run(main)
