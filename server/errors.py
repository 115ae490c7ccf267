"""The one error envelope both transports return, built from core.errors.

    {"error": {"code": "not_found", "message": "unknown session 'x' …", "field": "session_id",
               "details": {...}}}

Only RoboHarnessError text reaches a client; anything else becomes a generic "internal" envelope
(the traceback stays in the server log). :class:`ErrorBody` is its schema: MCP clients find it in every
tool's ``_meta`` (``roboharness/errorSchema``), so the codes an error can carry are an ``enum`` there.
"""

from __future__ import annotations

import logging
from typing import Any

from pydantic import BaseModel, Field

from core.errors import INTERNAL_MESSAGE, ErrorCode, RoboHarnessError

log = logging.getLogger("roboharness.server")

ERROR_SCHEMA_META_KEY = "roboharness/errorSchema"


class ErrorBody(BaseModel):
    """What a failed tool call carries instead of its result (MCP: ``_meta["roboharness/error"]``)."""

    code: ErrorCode = Field(description="stable error code, one per class of the exception tree (core/errors.py)")
    message: str = Field(description="what went wrong, for the agent to read")
    field: str | None = Field(None, description="the argument at fault (dotted path), if one is")
    details: dict[str, Any] = Field(default_factory=dict, description="structured context, e.g. suggestions")


ERROR_SCHEMA: dict[str, Any] = ErrorBody.model_json_schema()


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
