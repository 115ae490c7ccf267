"""One tool pipeline (Tool.run): the same scenario table over in-process MCP, MCP over streamable HTTP,
the plain HTTP API and its NDJSON stream — validation, handler errors, result validation, progress and
cancellation behave the same whichever way a client connects."""

from __future__ import annotations

from collections.abc import AsyncIterator, Awaitable, Callable, Iterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import anyio
import httpx
import pytest
from mcp import Client
from pydantic import BaseModel, Field

from server.http_app import create_app
from server.mcp_app import RoboHarnessMCP
from server.services import build_context, make_resources
from tests.server import scenarios
from tests.server.helpers import fake_settings, live_uvicorn
from tools.catalog import build_registry
from tools.registry import tool

TRANSPORTS = ("mcp", "mcp-http", "http", "http-stream")


class _In(BaseModel):
    secret: str = Field(default="hunter2", max_length=16, description="a value that must not leak")


class _Out(BaseModel):
    ok: bool = Field(description="always true")
    n: int = Field(description="a count")


@tool("crash", "session", _In, _Out)
def crash(inp: _In, ctx: Any) -> _Out:
    """Always fails with a bug (for tests)."""
    raise ZeroDivisionError(f"bug while holding {inp.secret}")


@tool("wrong_result", "session", _In, _Out)
def wrong_result(inp: _In, ctx: Any) -> Any:
    """Returns something that is not its result model (for tests)."""
    return {"ok": "not a boolean", "secret": inp.secret}


@tool("dict_result", "session", _In, _Out)
def dict_result(inp: _In, ctx: Any) -> Any:
    """Returns its result as a plain dict, which the pipeline validates into the model (for tests)."""
    return {"ok": True, "n": len(inp.secret)}


def _server(tmp: Path) -> RoboHarnessMCP:
    settings = fake_settings(tmp, busy_wait_s=0.3)
    registry = build_registry(evaluation=settings.evaluation)  # the evaluator's server: get_goal_status too
    for t in (crash, wrong_result, dict_result):
        registry.add(t)
    return RoboHarnessMCP(registry, build_context(settings, {"resources": lambda: make_resources(settings)}))


@pytest.fixture(scope="module")
def served(tmp_path_factory) -> Iterator[tuple[RoboHarnessMCP, str]]:
    tmp = tmp_path_factory.mktemp("pipeline")
    mcp = _server(tmp)
    with live_uvicorn(create_app(mcp, fake_settings(tmp, busy_wait_s=0.3))) as url:
        yield mcp, url
    mcp.context.service("sessions").close_all()


@asynccontextmanager
async def _driver(kind: str, mcp: RoboHarnessMCP, url: str) -> AsyncIterator[scenarios.Driver]:
    if kind in ("mcp", "mcp-http"):
        async with Client(mcp if kind == "mcp" else f"{url}/mcp") as client:
            yield scenarios.McpDriver(client, kind)
        return
    async with httpx.AsyncClient(base_url=url, timeout=60) as http:
        yield scenarios.HttpDriver(http, stream=kind == "http-stream")


def _with_session(kind: str, served: tuple[RoboHarnessMCP, str],
                  body: Callable[[scenarios.Driver, str], Awaitable[None]]) -> None:
    mcp, url = served

    async def main() -> None:
        with anyio.fail_after(120):
            async with _driver(kind, mcp, url) as driver:
                started = await driver.call("start_session", {"suite": "fake", "task": 0})
                assert started.ok and started.data is not None, started
                sid = started.data["session_id"]
                try:
                    await body(driver, sid)
                finally:
                    assert (await driver.call("end_session", {"session_id": sid})).ok

    anyio.run(main)


SCENARIOS = {  # the behaviour each row of the table proves, whichever way the client connects
    "every_error_row_reads_the_same": scenarios.error_rows,
    "a_long_tool_reports_progress_and_its_result": scenarios.progress_rows,
    "an_abandoned_long_call_stops_its_handler_and_frees_the_session": scenarios.cancel_rows,
    "a_busy_session_is_invalid_state": scenarios.busy_rows,
}


@pytest.mark.parametrize("kind", TRANSPORTS)
@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_the_scenario_reads_the_same_on_every_transport(scenario, kind, served) -> None:
    _with_session(kind, served, SCENARIOS[scenario])


@pytest.mark.parametrize("kind", TRANSPORTS)
def test_a_handlers_dict_is_validated_into_the_result_model(kind, served) -> None:
    async def body(driver: scenarios.Driver, sid: str) -> None:
        got = await driver.call("dict_result", {"secret": "abc"})
        assert got.ok and got.data == {"ok": True, "n": 3}, (kind, got)

    _with_session(kind, served, body)


def test_a_crash_is_logged_with_its_cause_once(served, caplog) -> None:
    mcp, _ = served

    async def main() -> None:
        with pytest.raises(Exception) as err:
            await mcp.registry.call("crash", {}, mcp.context)
        assert type(err.value).__name__ == "InternalError" and isinstance(err.value.__cause__, ZeroDivisionError)

    with caplog.at_level("ERROR", logger="roboharness.tools"):
        anyio.run(main)
    crashes = [r for r in caplog.records if "crash" in r.getMessage()]
    assert len(crashes) == 1 and crashes[0].exc_info is not None
