"""A tool's fast path (Tool.fast): a cached policy card is answered on the event loop, the same result
as the worker-thread handler, on MCP and on the HTTP API; a changed card goes back to the handler."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import anyio
import pytest
from fastapi.testclient import TestClient
from mcp import Client
from pydantic import BaseModel, Field

from core.paths import POLICY_CARDS_DIR
from policies.cards import CardRepository
from server.http_app import create_app
from tests.server.helpers import build_test_mcp, fake_settings
from tools.registry import tool


@pytest.fixture
def server(tmp_path: Path):
    shipped = tmp_path / "cards"
    shipped.mkdir()
    (shipped / "tamp.md").write_text((POLICY_CARDS_DIR / "tamp.md").read_text(encoding="utf-8"), encoding="utf-8")
    repo = CardRepository(shipped, history_dir=tmp_path / "history")
    srv = build_test_mcp(tmp_path)
    srv.context.factories["cards"] = lambda: repo
    calls = {"handler": 0}
    t = srv.registry.get("get_policy_card")

    def counted(inp, ctx):  # type: ignore[no-untyped-def]
        calls["handler"] += 1
        return t.handler(inp, ctx)

    srv.registry._tools["get_policy_card"] = dataclasses.replace(t, handler=counted)  # noqa: SLF001
    yield srv, shipped, calls
    srv.context.service("sessions").close_all()


def test_a_cached_card_skips_the_worker_thread_and_an_edit_does_not(server) -> None:
    srv, shipped, calls = server

    async def main() -> list[dict]:
        out = []
        async with Client(srv) as client:
            for _ in range(3):
                r = await client.call_tool("get_policy_card", {"name": "tamp"})
                assert not r.is_error
                assert json.loads(r.content[0].text) == r.structured_content  # text = the same JSON
                out.append(r.structured_content)
            text = (shipped / "tamp.md").read_text(encoding="utf-8")
            (shipped / "tamp.md").write_text(re.sub(r"^version: \d+$", "version: 33", text, count=1, flags=re.M),
                                             encoding="utf-8")
            out.append((await client.call_tool("get_policy_card", {"name": "tamp"})).structured_content)
            out.append((await client.call_tool("get_policy_card", {"name": "tamp"})).structured_content)
        return out

    results = anyio.run(main)
    assert results[0] == results[1] == results[2]
    assert results[3]["version"] == results[4]["version"] == 33
    assert calls["handler"] == 2  # the first read and the first read after the edit; the rest were cached


def test_the_http_api_serves_the_same_card_from_the_fast_path(server, tmp_path: Path) -> None:
    srv, _, calls = server
    with TestClient(create_app(srv, fake_settings(tmp_path)), base_url="http://127.0.0.1") as http:
        first = http.post("/tools/get_policy_card", json={"name": "tamp"})
        second = http.post("/tools/get_policy_card", json={"name": "tamp"})
    assert first.status_code == second.status_code == 200 and first.json() == second.json()
    assert calls["handler"] == 1


def test_an_unknown_card_still_gets_the_handlers_error(server) -> None:
    srv, _, _ = server

    async def main() -> str:
        async with Client(srv) as client:
            await client.call_tool("get_policy_card", {"name": "tamp"})
            r = await client.call_tool("get_policy_card", {"name": "tampp"})
            assert r.is_error
            return r.content[0].text

    assert "did you mean 'tamp'" in anyio.run(main)


class _In(BaseModel):
    n: int = Field(default=0, description="a number")


class _Out(BaseModel):
    n: int = Field(description="the number")


def test_only_a_read_only_short_tool_may_have_a_fast_path() -> None:
    def fast(inp, ctx):  # type: ignore[no-untyped-def]
        return None

    def handler(inp, ctx):  # type: ignore[no-untyped-def]
        """Return the number."""
        return _Out(n=inp.n)

    assert tool("ok", "session", _In, _Out, read_only=True, fast=fast)(handler).fast is fast
    with pytest.raises(ValueError, match="fast path"):
        tool("writes", "session", _In, _Out, fast=fast)(handler)
    with pytest.raises(ValueError, match="fast path"):
        tool("long", "session", _In, _Out, read_only=True, long_running=True, fast=fast)(handler)


def test_a_listed_suite_is_answered_by_the_fast_path(tmp_path: Path) -> None:
    srv = build_test_mcp(tmp_path)
    calls = {"handler": 0}
    t = srv.registry.get("list_tasks")

    def counted(inp, ctx):  # type: ignore[no-untyped-def]
        calls["handler"] += 1
        return t.handler(inp, ctx)

    srv.registry._tools["list_tasks"] = dataclasses.replace(t, handler=counted)  # noqa: SLF001

    async def main() -> list[dict]:
        async with Client(srv) as client:
            out = [(await client.call_tool("list_tasks", {"suite": "fake", "limit": n})).structured_content
                   for n in (5, 5, 1)]
            unknown = await client.call_tool("list_tasks", {"suite": "no_such_suite"})
            assert unknown.is_error and "unknown suite" in unknown.content[0].text
            return out

    try:
        first, second, limited = anyio.run(main)
    finally:
        srv.context.service("sessions").close_all()
    assert first == second and first["total"] == 2 and len(limited["tasks"]) == 1
    assert calls["handler"] == 2  # the first listing, and the unknown suite (never cached)


def test_an_unchanged_card_is_encoded_once_and_an_edit_is_encoded_afresh(server, monkeypatch) -> None:
    srv, shipped, _ = server
    from tools.card_tools import GetPolicyCardResult

    dumps = {"n": 0}
    original = GetPolicyCardResult.model_dump_json

    def counted(self, **kw):  # type: ignore[no-untyped-def]
        dumps["n"] += 1
        return original(self, **kw)

    monkeypatch.setattr(GetPolicyCardResult, "model_dump_json", counted)

    async def main() -> list[dict]:
        out = []
        async with Client(srv) as client:
            for i in range(4):  # the slow first read, then three fast ones (one encoding for all three)
                r = await client.call_tool("get_policy_card", {"name": "tamp"})
                assert json.loads(r.content[0].text) == r.structured_content
                out.append(r.structured_content)
                if i == 2:  # a client's copy is its own: changing it cannot reach the server's cached answer
                    r.structured_content["front_matter"]["summary"] = "changed by the client"
            text = (shipped / "tamp.md").read_text(encoding="utf-8")
            (shipped / "tamp.md").write_text(re.sub(r"^version: \d+$", "version: 44", text, count=1, flags=re.M),
                                             encoding="utf-8")
            for _ in range(3):  # slow read of the edit, a fast one (encoded), a fast one (reused)
                r = await client.call_tool("get_policy_card", {"name": "tamp"})
                assert json.loads(r.content[0].text) == r.structured_content
                out.append(r.structured_content)
        return out

    out = anyio.run(main)
    assert out[0] == out[1] == out[3] and out[3]["front_matter"]["summary"] != "changed by the client"
    assert [o["version"] for o in out[4:]] == [44, 44, 44]
    assert out[4]["front_matter"]["summary"] == out[0]["front_matter"]["summary"]
    assert dumps["n"] == 4  # slow, first fast, slow after the edit, first fast after it
