"""The HTTP adapter: FastAPI routes generated from the same registry, with MCP mounted at /mcp.

    POST /tools/{name}     body = the tool's input model, response = its result model; a long tool
                           streams progress lines first with Accept: application/x-ndjson
    GET  /tools            every tool with its input/output schemas and annotations
    GET  /resources?uri=…  a stored resource (frames, cards, prompts, session status)
    GET  /health           liveness; /openapi.json and /docs come from FastAPI
    /mcp                   MCP over streamable HTTP (same registry, same sessions)

Errors use the one envelope of server/errors.py with HTTP statuses from core.errors (422 with the
field path for invalid input). A guard in front of everything enforces DNS-rebinding protection
(Host/Origin), the bearer token when one is configured, and the request-size limit.
"""

from __future__ import annotations

import hmac
import inspect
import json
from collections.abc import AsyncIterator, Callable, Coroutine
from contextlib import asynccontextmanager
from typing import Any

import anyio
import anyio.to_thread
from fastapi import Body, FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from fastapi.routing import APIRoute
from mcp.server.transport_security import TransportSecuritySettings
from pydantic import BaseModel
from starlette.routing import Route
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from core.errors import Cancelled, InvalidInput, RoboHarnessError
from server.errors import RequestTooLarge, envelope
from server.http_stream import cancel_on_disconnect, stream_tool, wants_stream
from server.mcp_app import RoboHarnessMCP
from server.settings import Settings, is_loopback
from tools.context import ToolContext
from tools.registry import Tool, ToolOutput, ToolRegistry

MCP_PATH = "/mcp"


def security_settings(settings: Settings, host: str, port: int | None = None) -> TransportSecuritySettings:
    """Allowed Host/Origin values: loopback names, plus the bound address and any configured extras."""
    hosts = ["127.0.0.1:*", "localhost:*", "[::1]:*", "127.0.0.1", "localhost", "[::1]"]
    origins = ["http://127.0.0.1:*", "http://localhost:*", "http://[::1]:*"]
    if not is_loopback(host) and host not in ("0.0.0.0", "::"):
        hosts += [f"{host}:*", host]
        origins += [f"http://{host}:*", f"https://{host}:*"]
    hosts += list(settings.allowed_hosts)
    origins += list(settings.allowed_origins)
    return TransportSecuritySettings(enable_dns_rebinding_protection=True, allowed_hosts=hosts,
                                     allowed_origins=origins)


def _error(status: int, code: str, message: str, **extra: Any) -> JSONResponse:
    return JSONResponse({"error": {"code": code, "message": message, **extra}}, status_code=status)


class Guard:
    """ASGI middleware: rebinding protection, bearer token, body-size limit — before any route runs."""

    OPEN_PATHS = ("/health",)

    def __init__(self, app: ASGIApp, settings: Settings, security: TransportSecuritySettings,
                 direct: dict[str, ASGIApp] | None = None):
        self.app = app
        self.token = settings.token.get_secret_value() if settings.token else None
        self.max_bytes = settings.max_request_bytes
        self.security = security
        # Exact paths served by their ASGI app straight after the checks (the MCP endpoint): FastAPI's
        # middleware stack and a match against every tool route cost ~80 µs a request, which is ~4% of
        # an MCP round trip; the routes stay in the FastAPI app too, for anything else that reaches it.
        self.direct = dict(direct or {})

    def _host_ok(self, host: str | None) -> bool:
        if not host:
            return False
        for allowed in self.security.allowed_hosts:
            if host == allowed or (allowed.endswith(":*") and host.startswith(allowed[:-1])):
                return True
        return False

    def _origin_ok(self, origin: str | None) -> bool:
        if not origin:
            return True
        for allowed in self.security.allowed_origins:
            if origin == allowed or (allowed.endswith(":*") and origin.startswith(allowed[:-1])):
                return True
        return False

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        if not self._host_ok(headers.get("host")):
            await _error(421, "invalid_host", "Host header not allowed (DNS-rebinding protection)")(scope, receive, send)
            return
        if not self._origin_ok(headers.get("origin")):
            await _error(403, "invalid_origin", "Origin not allowed (DNS-rebinding protection)")(scope, receive, send)
            return
        if self.token and scope["path"] not in self.OPEN_PATHS:
            given = headers.get("authorization", "")
            if not (given.startswith("Bearer ") and hmac.compare_digest(given[7:].encode(), self.token.encode())):
                resp = _error(401, "unauthorized", "a valid bearer token is required (Authorization: Bearer …)")
                resp.headers["WWW-Authenticate"] = "Bearer"
                await resp(scope, receive, send)
                return
        declared = headers.get("content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            await self._too_large(scope, receive, send)
            return
        received = 0

        async def limited() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    raise self._too_large_error()
            return message

        direct = self.direct.get(scope["path"])
        if direct is not None:
            await self._direct(direct, scope, receive, limited, send)
            return
        try:
            await self.app(scope, limited, send)
        except RequestTooLarge:
            await self._too_large(scope, receive, send)

    async def _direct(self, app: ASGIApp, scope: Scope, receive: Receive, limited: Receive, send: Send) -> None:
        """What the FastAPI app's handlers did for a route: 413 for an oversize body, the envelope (no
        traceback; it goes to the log) for an unexpected error before the response started."""
        started = False

        async def tracked(message: Message) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await app(scope, limited, tracked)
        except RequestTooLarge:
            if started:
                raise
            await self._too_large(scope, receive, send)
        except Exception as exc:
            if started:
                raise
            env, status = envelope(exc)
            await JSONResponse(env, status_code=status)(scope, receive, send)

    def _too_large_error(self) -> RequestTooLarge:
        return RequestTooLarge(f"request body exceeds {self.max_bytes} bytes")

    async def _too_large(self, scope: Scope, receive: Receive, send: Send) -> None:
        env, status = envelope(self._too_large_error())
        await JSONResponse(env, status_code=status)(scope, receive, send)


class ToolInfo(BaseModel):
    name: str
    group: str
    title: str
    description: str
    annotations: dict[str, Any]
    long_running: bool
    input_schema: dict[str, Any]
    output_schema: dict[str, Any]


def _tool_info(t: Tool) -> ToolInfo:
    a = t.annotations()
    return ToolInfo(name=t.name, group=t.group, title=a["title"], description=t.description, annotations=a,
                    long_running=t.long_running, input_schema=t.input_schema(), output_schema=t.output_schema())


class ToolRoute(APIRoute):
    """``POST /tools/{name}``: FastAPI documents the tool's body and result models (OpenAPI), but the
    request is served by Tool.run (tools/registry.py), so it is validated, run, cancelled and encoded
    exactly as over MCP; FastAPI's own body validation never runs."""

    def __init__(self, t: Tool, context: ToolContext):
        self._serve = _tool_handler(t, context)
        super().__init__(f"/tools/{t.name}", _documented(t), methods=["POST"], response_model=t.result_model,
                         tags=[t.group], summary=t.description.splitlines()[0], description=t.description,
                         name=t.name)

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        return self._serve


def _documented(t: Tool) -> Callable[..., Any]:
    """A stand-in endpoint whose signature tells FastAPI the body model (for the OpenAPI document only)."""
    optional = all(not f.is_required() for f in t.input_model.model_fields.values())

    async def documented(body: Any) -> Any:  # never called: ToolRoute serves the request
        raise NotImplementedError

    default = Body(default=None) if optional else Body()
    annotation = (t.input_model | None) if optional else t.input_model
    documented.__signature__ = inspect.Signature(  # type: ignore[attr-defined]
        [inspect.Parameter("body", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=default, annotation=annotation)])
    documented.__name__ = f"tool_{t.name}"
    return documented


def _tool_handler(t: Tool, context: ToolContext) -> Callable[[Request], Coroutine[Any, Any, Response]]:
    async def serve(request: Request) -> Response:
        try:
            arguments = await _arguments(request)
            if t.long_running and wants_stream(request):  # progress as JSON lines, then the result
                return stream_tool(t, arguments, context, request)
            out = await (_until_disconnect(t, arguments, context, request) if t.long_running
                         else t.run(arguments, context))
        except RoboHarnessError as exc:
            env, status = envelope(exc)
            return JSONResponse(env, status_code=status)
        return Response(out.text, media_type="application/json")

    return serve


async def _arguments(request: Request) -> dict[str, Any] | None:
    """The JSON body as the tool's arguments (None for an empty body: every field takes its default)."""
    body = await request.body()
    if not body.strip():
        return None
    try:
        return json.loads(body)  # type: ignore[no-any-return]  # not an object: the input model says so
    except ValueError as exc:
        raise InvalidInput(f"the request body is not valid JSON: {exc}", field="(root)") from None


async def _until_disconnect(t: Tool, arguments: dict[str, Any] | None, context: ToolContext,
                            request: Request) -> ToolOutput:
    """Tool.run for a long tool, cancelled when its HTTP client goes away (the handler stops at its next
    cancellation check and frees its session). Errors are caught inside the task group, so they leave it
    as themselves, never wrapped in an ExceptionGroup."""
    outcome: list[ToolOutput | RoboHarnessError] = []
    async with anyio.create_task_group() as tg:
        tg.start_soon(cancel_on_disconnect, request, tg.cancel_scope)
        try:
            outcome.append(await t.run(arguments, context))
        except RoboHarnessError as exc:
            outcome.append(exc)
        tg.cancel_scope.cancel()
    if not outcome:
        raise Cancelled("the HTTP client went away")
    if isinstance(outcome[0], RoboHarnessError):
        raise outcome[0]
    return outcome[0]


def create_app(mcp: RoboHarnessMCP, settings: Settings, host: str = "127.0.0.1") -> ASGIApp:
    registry: ToolRegistry = mcp.registry
    security = security_settings(settings, host)
    mcp_app = mcp.streamable_http_app(streamable_http_path=MCP_PATH, transport_security=security,
                                      max_request_body_size=settings.max_request_bytes, host=host)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        sessions = mcp.context.service("sessions")
        sessions.start_reaper()
        try:
            async with mcp.session_manager.run():
                yield
        finally:
            sessions.close_all()

    app = FastAPI(title="RoboHarness", version="0.1.0", lifespan=lifespan,
                  description="The RoboHarness tools as REST routes (the same registry as the MCP server at /mcp). "
                              "Errors: {\"error\": {code, message, field?, details?}}.")

    @app.exception_handler(RequestValidationError)
    async def invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [{"field": ".".join(str(p) for p in e["loc"] if p != "body") or "(root)", "message": e["msg"],
                   "type": e["type"]} for e in exc.errors()]
        first = errors[0] if errors else {"field": "(root)", "message": "invalid request"}
        err = InvalidInput(f"invalid argument {first['field']!r}: {first['message']}", field=first["field"],
                           details={"errors": errors})
        return JSONResponse({"error": err.to_dict()}, status_code=422)

    @app.exception_handler(RoboHarnessError)
    async def known(request: Request, exc: RoboHarnessError) -> JSONResponse:
        env, status = envelope(exc)
        return JSONResponse(env, status_code=status)

    @app.exception_handler(Exception)
    async def unknown(request: Request, exc: Exception) -> JSONResponse:
        env, status = envelope(exc)
        return JSONResponse(env, status_code=status)

    @app.get("/health", tags=["server"])
    async def health() -> dict[str, Any]:
        return {"status": "ok", "tools": len(registry), "sessions": len(mcp.context.service("sessions"))}

    @app.get("/tools", tags=["server"], response_model=list[ToolInfo])
    async def list_tools() -> list[ToolInfo]:
        return [_tool_info(t) for t in registry]

    @app.get("/resources", tags=["server"], responses={200: {"content": {"application/octet-stream": {}}}})
    async def read_resource(uri: str = Query(description="roboharness:// URI")) -> Response:
        content, mime = await anyio.to_thread.run_sync(mcp.context.service("resources").read, uri)
        return Response(content=content, media_type=mime)

    for t in registry:
        app.router.routes.append(ToolRoute(t, mcp.context))

    @app.post("/tools/{name}", tags=["server"], include_in_schema=False)
    async def unknown_tool(name: str) -> JSONResponse:
        try:
            registry.get(name)
        except RoboHarnessError as exc:
            env, status = envelope(exc)
            return JSONResponse(env, status_code=status)
        return _error(405, "invalid_state", "use the tool's own route")  # unreachable: real tools match first

    app.router.routes.extend(mcp_app.routes)
    direct = {r.path: r.app for r in mcp_app.routes if isinstance(r, Route) and r.path == MCP_PATH}
    return Guard(app, settings, security, direct)
