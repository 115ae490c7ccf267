"""Build the server (registry + services + adapters) and run it over stdio or HTTP."""

from __future__ import annotations

import logging
import sys
from typing import TYPE_CHECKING

from server.mcp_app import RoboHarnessMCP
from server.services import build_context
from server.settings import Settings, check_bind, load_settings
from tools.catalog import build_registry

if TYPE_CHECKING:
    from starlette.types import ASGIApp


def build_mcp(settings: Settings | None = None) -> RoboHarnessMCP:
    settings = settings or Settings()
    return RoboHarnessMCP(build_registry(evaluation=settings.evaluation), build_context(settings),
                          log_level=settings.log_level)


def build_http(settings: Settings | None = None, host: str | None = None) -> ASGIApp:
    from server.http_app import create_app

    settings = settings or Settings()
    host = host or settings.host
    check_bind(settings, host)
    return create_app(build_mcp(settings), settings, host)


def serve(stdio: bool = False, http: bool = False, host: str | None = None, port: int | None = None) -> int:
    """`roboharness serve`: MCP over stdio (the default), or HTTP API + MCP at /mcp with --http."""
    settings = load_settings()
    # stdout is the MCP channel under stdio: every log line goes to stderr.
    logging.basicConfig(stream=sys.stderr, level=settings.log_level.upper(),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if not http:
        mcp = build_mcp(settings)
        sessions = mcp.context.service("sessions")
        sessions.start_reaper()
        try:
            mcp.run("stdio")
        finally:
            mcp.close()
            sessions.close_all()
        return 0
    import uvicorn

    from server.http_protocol import EnvelopeH11Protocol

    host = host or settings.host
    port = port if port is not None else settings.port
    app = build_http(settings, host)
    print(f"roboharness: HTTP API on http://{host}:{port} (docs /docs), MCP at http://{host}:{port}/mcp",
          file=sys.stderr)
    uvicorn.run(app, host=host, port=port, log_level=settings.log_level.lower(), access_log=False,
                http=EnvelopeH11Protocol)
    return 0
