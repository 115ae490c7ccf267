"""Sessions belong to the client that started them: two clients with their own tokens, over the HTTP API
and MCP over HTTP. Another client's session does not exist for you — not in an error, a listing, a
completion or a resource — and only the admin token lists everyone's."""

from __future__ import annotations

import json
from collections.abc import Iterator

import anyio
import httpx
import httpx2
import pytest
from mcp import Client
from mcp.client.streamable_http import streamable_http_client
from mcp.shared.exceptions import MCPError
from mcp_types import ResourceTemplateReference

from server.http_app import create_app
from tests.server.helpers import build_test_mcp, fake_settings, live_uvicorn, served

ALICE, BOB, ADMIN = "alice-token-0123456789", "bob-token-0123456789ab", "admin-token-0123456789"
TOKENS = {"tokens": {"alice": ALICE, "bob": BOB}, "admin_token": ADMIN, "max_sessions": 3}


@pytest.fixture(scope="module")
def url(tmp_path_factory) -> Iterator[str]:
    with served(tmp_path_factory.mktemp("ownership"), **TOKENS) as base:
        yield base


def _as(token: str, base: str) -> httpx.Client:
    return httpx.Client(base_url=base, timeout=30, headers={"authorization": f"Bearer {token}"})


def test_another_clients_session_does_not_exist_for_you(url) -> None:
    with _as(ALICE, url) as alice, _as(BOB, url) as bob:
        sid = alice.post("/tools/start_session", json={"suite": "fake", "task": 0}).json()["session_id"]
        assert len(sid) == 32 and int(sid, 16) >= 0  # 128 random bits, minted by the server
        mine = bob.post("/tools/start_session", json={"suite": "fake", "task": 1}).json()["session_id"]
        for tool, args in (("get_goal_status", {"session_id": sid}), ("hold_position", {"session_id": sid, "steps": 2}),
                           ("end_session", {"session_id": sid}),
                           ("get_observation", {"session_id": sid, "cameras": ["agentview"]})):
            r = bob.post(f"/tools/{tool}", json=args)
            assert r.status_code == 404 and r.json()["error"]["field"] == "session_id", (tool, r.text)
            details = r.json()["error"]["details"]  # his own ids only; hers only echoed as he typed it
            assert details["choices"] == [mine] and details["suggestions"] == [] and details["name"] == sid
        unknown = bob.post("/tools/get_goal_status", json={"session_id": "nope"})
        assert sid not in unknown.text and mine in unknown.text
        status = f"roboharness://sessions/{sid}/status"
        assert bob.get("/resources", params={"uri": status}).status_code == 404
        assert json.loads(alice.get("/resources", params={"uri": status}).text)["live"] is True
        frame = alice.post("/tools/get_observation", json={"session_id": sid, "cameras": ["wrist"],
                                                          "image_size": 32}).json()["images"][0]["resource"]["uri"]
        assert alice.get("/resources", params={"uri": frame}).status_code == 200
        refused = bob.get("/resources", params={"uri": frame})
        assert refused.status_code == 404 and not any(sid in c for c in refused.json()["error"]["details"]["choices"])
        assert alice.post("/tools/get_goal_status", json={"session_id": sid}).status_code == 200  # untouched
        for who, s in ((alice, sid), (bob, mine)):
            assert who.post("/tools/end_session", json={"session_id": s}).status_code == 200


def test_the_capacity_error_names_only_your_own_sessions(url) -> None:
    with _as(ALICE, url) as alice, _as(BOB, url) as bob:
        hers = [alice.post("/tools/start_session", json={"suite": "fake", "task": 0}).json()["session_id"]
                for _ in range(2)]
        his = bob.post("/tools/start_session", json={"suite": "fake", "task": 0}).json()["session_id"]
        full = bob.post("/tools/start_session", json={"suite": "fake", "task": 0})
        assert full.status_code == 429 and his in full.text and not any(h in full.text for h in hers)
        assert full.json()["error"]["details"]["live"] == [his]
        for who, s in ((alice, hers[0]), (alice, hers[1]), (bob, his)):
            who.post("/tools/end_session", json={"session_id": s})


def test_mcp_over_http_completion_and_resources_show_only_your_own(url) -> None:
    with _as(ALICE, url) as alice:
        sid = alice.post("/tools/start_session", json={"suite": "fake", "task": 0}).json()["session_id"]

    async def main() -> None:
        with anyio.fail_after(60):
            async with httpx2.AsyncClient(headers={"authorization": f"Bearer {BOB}"}) as h:
                async with Client(streamable_http_client(f"{url}/mcp", http_client=h)) as bob:
                    ref = ResourceTemplateReference(type="ref/resource",
                                                    uri="roboharness://sessions/{session_id}/status")
                    got = await bob.complete(ref, {"name": "session_id", "value": ""})
                    assert sid not in got.completion.values
                    listed = {str(r.uri) for r in (await bob.list_resources()).resources}
                    assert not any(sid in u for u in listed)
                    with pytest.raises(MCPError):
                        await bob.read_resource(f"roboharness://sessions/{sid}/status")
                    r = await bob.call_tool("get_goal_status", {"session_id": sid})
                    assert r.is_error and r.meta["roboharness/error"]["code"] == "not_found"
            async with httpx2.AsyncClient(headers={"authorization": f"Bearer {ALICE}"}) as h:
                async with Client(streamable_http_client(f"{url}/mcp", http_client=h)) as alice_mcp:
                    got = await alice_mcp.complete(ref, {"name": "session_id", "value": sid[:4]})
                    assert sid in got.completion.values  # hers, across connections: the token is the client
                    assert not (await alice_mcp.call_tool("end_session", {"session_id": sid})).is_error

    anyio.run(main)


def test_only_the_admin_token_lists_every_clients_sessions(url, tmp_path) -> None:
    with _as(ALICE, url) as alice, _as(BOB, url) as bob, _as(ADMIN, url) as admin:
        sid = alice.post("/tools/start_session", json={"suite": "fake", "task": 0}).json()["session_id"]
        assert bob.get("/admin/sessions").status_code == 401
        assert admin.post("/tools/list_suites").status_code == 401  # the admin token is no client's
        listed = admin.get("/admin/sessions").json()
        assert [(s["owner"], s["session_id"]) for s in listed] == [("token:alice", sid)]
        alice.post("/tools/end_session", json={"session_id": sid})
    settings = fake_settings(tmp_path)
    with live_uvicorn(create_app(build_test_mcp(tmp_path), settings)) as plain:  # started without an admin token
        r = httpx.get(f"{plain}/admin/sessions")
        assert r.status_code == 404 and r.json()["error"]["code"] == "not_found"
