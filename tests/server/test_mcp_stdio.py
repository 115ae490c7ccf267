"""MCP end to end over stdio: the SDK Client spawns `roboharness serve --stdio` as a real process."""

from __future__ import annotations

import anyio
from mcp import Client, StdioServerParameters

from tests.server import scenarios
from tests.server.helpers import ROOT, child_env, roboharness_exe


def test_stdio_server_lists_calls_reads_reports_progress_and_cancels(tmp_path):
    params = StdioServerParameters(command=roboharness_exe(), args=["serve", "--stdio"], env=child_env(tmp_path),
                                   cwd=str(ROOT))

    async def main() -> None:
        with anyio.fail_after(120):
            async with Client(params) as client:
                sid = await scenarios.list_and_call(client)
                await scenarios.bad_inputs_leave_session_intact(client, sid)
                await scenarios.progress_then_cancel(client, sid)
                card_uris = [str(r.uri) for r in (await client.list_resources()).resources
                             if str(r.uri).startswith("roboharness://cards/")]
                if card_uris:  # policy cards are written by the policies engineers
                    text = (await client.read_resource(card_uris[0])).contents[0].text
                    assert text.startswith("---")
                assert not (await client.call_tool("end_session", {"session_id": sid})).is_error

    anyio.run(main)


def test_stdio_legacy_handshake_serves_logging_and_subscriptions(tmp_path):
    params = StdioServerParameters(command=roboharness_exe(), args=["serve", "--stdio"], env=child_env(tmp_path),
                                   cwd=str(ROOT))
    logs: list[object] = []
    updates: list[str] = []

    async def on_log(params) -> None:
        logs.append(params.data)

    async def on_message(message) -> None:
        root = getattr(message, "root", message)
        if getattr(root, "method", None) == "notifications/resources/updated":
            updates.append(root.params.uri)

    async def main() -> None:
        with anyio.fail_after(120):
            async with Client(params, mode="legacy", logging_callback=on_log, message_handler=on_message) as client:
                caps = client.server_capabilities
                assert caps.logging is not None and caps.completions is not None and caps.resources.subscribe
                await client.set_logging_level("info")
                r = await client.call_tool("start_session", {"suite": "fake", "task": 0})
                sid, uri = r.structured_content["session_id"], r.structured_content["status_resource"]
                await client.subscribe_resource(uri)
                await client.call_tool("hold_position", {"session_id": sid, "steps": 2})
                await client.send_ping()
                with anyio.fail_after(10):
                    while not updates:
                        await client.send_ping()
                assert updates[0] == uri
                assert any(isinstance(x, dict) and x.get("tool") == "hold_position" for x in logs), logs
                await client.unsubscribe_resource(uri)

    anyio.run(main)
