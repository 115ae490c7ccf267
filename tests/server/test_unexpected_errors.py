"""A handler that crashes: both transports answer with the generic internal envelope, never a trace."""

from __future__ import annotations

import anyio
import httpx
from mcp import Client
from pydantic import BaseModel, Field

from server.http_app import create_app
from server.mcp_app import RoboHarnessMCP
from server.services import build_context
from tests.server.helpers import fake_settings, live_uvicorn
from tools.registry import ToolRegistry, tool


class CrashInput(BaseModel):
    secret: str = Field(default="hunter2", description="a value that must not leak")


class CrashResult(BaseModel):
    ok: bool = Field(description="never returned")


@tool("crash", "session", CrashInput, CrashResult)
def crash(inp: CrashInput, ctx) -> CrashResult:
    """Always fails with a bug (for tests)."""
    raise ZeroDivisionError(f"bug while holding {inp.secret}")


def test_crashes_become_generic_internal_errors(tmp_path):
    settings = fake_settings(tmp_path)
    mcp = RoboHarnessMCP(ToolRegistry([crash]), build_context(settings))

    async def main() -> None:
        async with Client(mcp) as client:
            r = await client.call_tool("crash", {})
            assert r.is_error and r.meta["roboharness/error"]["code"] == "internal"
            assert "hunter2" not in r.content[0].text and "Traceback" not in r.content[0].text

    anyio.run(main)
    with live_uvicorn(create_app(mcp, settings)) as url:
        r = httpx.post(f"{url}/tools/crash", json={}, timeout=30)
        assert r.status_code == 500 and r.json()["error"]["code"] == "internal"
        assert "hunter2" not in r.text and "ZeroDivision" not in r.text
