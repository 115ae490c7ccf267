"""What an MCP tool call answers, and who asked: shared by the MCP adapter (server/mcp_app.py) and the
tasks extension (server/mcp_tasks.py), so a call answered at once and one answered through a task carry
the same result.

    tool_result(out)     the structured content, the same JSON as text, and a resource link per ResourceRef
    error_result(exc)    isError with readable text, the error envelope under _meta["roboharness/error"]
    principal(rctx)      the client of a request (tools/context.py)
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from mcp_types import CallToolResult, ResourceLink, TextContent

from server.errors import envelope, error_text
from server.guard import principal_of
from tools.context import HTTP_PRINCIPAL, LOCAL_PRINCIPAL
from tools.registry import ToolOutput
from tools.resources import ResourceRef

ERROR_META_KEY = "roboharness/error"


def tool_result(out: ToolOutput, with_links: bool) -> CallToolResult:
    # The text block carries the same JSON (the spec's backwards-compatible form).
    content: list[Any] = [TextContent(type="text", text=out.text)]
    for ref in (_links(out.model) if with_links else ()):
        content.append(ResourceLink(type="resource_link", uri=ref.uri, name=ref.name, mime_type=ref.mime_type,
                                    description=ref.description or None, size=ref.size_bytes))
    return CallToolResult(content=content, structured_content=out.data)


def error_result(exc: BaseException) -> CallToolResult:
    """An isError result: readable text for the agent, the envelope under ``_meta`` for programs.

    No structuredContent: clients validate it against the tool's output schema, which describes success.
    """
    env, _ = envelope(exc)
    return CallToolResult(content=[TextContent(type="text", text=error_text(env))], is_error=True,
                          _meta={ERROR_META_KEY: env["error"]})


def principal(rctx: Any) -> str:
    """The client a request comes from (tools/context.py): the one the HTTP guard named, or the local
    principal for stdio and in-process clients (requests without an HTTP request behind them)."""
    request = rctx.request if rctx is not None else None
    if request is None:
        return LOCAL_PRINCIPAL
    return principal_of(request.scope) or HTTP_PRINCIPAL


def _links(value: Any) -> Iterable[ResourceRef]:
    """Every ResourceRef inside a result, so the MCP content can carry proper resource links."""
    if isinstance(value, ResourceRef):
        yield value
    elif hasattr(value, "__pydantic_fields__") and not isinstance(value, type):
        for name in type(value).model_fields:
            yield from _links(getattr(value, name))
    elif isinstance(value, list | tuple):
        for v in value:
            yield from _links(v)
    elif isinstance(value, dict):
        for v in value.values():
            yield from _links(v)
