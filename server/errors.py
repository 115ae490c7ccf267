"""The one error envelope both transports return, built from core.errors.

    {"error": {"code": "not_found", "message": "unknown session 'x' …", "field": "session_id",
               "details": {...}}}

Only RoboHarnessError text reaches a client; anything else becomes a generic "internal" envelope
(the traceback stays in the server log).
"""

from __future__ import annotations

import logging
from typing import Any

from core.errors import INTERNAL_MESSAGE, RoboHarnessError

log = logging.getLogger("roboharness.server")


class RequestTooLarge(RoboHarnessError):
    """A request body beyond the server's limit (the HTTP guard counts it as it arrives)."""

    code = "request_too_large"
    http_status = 413


def envelope(exc: BaseException) -> tuple[dict[str, Any], int]:
    """(envelope, HTTP status) for any exception a handler raised."""
    if isinstance(exc, RoboHarnessError):
        return {"error": exc.to_dict()}, exc.http_status
    log.error("unexpected %s in a tool call", type(exc).__name__, exc_info=exc)
    return {"error": {"code": "internal", "message": INTERNAL_MESSAGE}}, 500


def error_text(env: dict[str, Any]) -> str:
    err = env["error"]
    where = f" (field {err['field']})" if err.get("field") else ""
    return f"[{err['code']}]{where} {err['message']}"
