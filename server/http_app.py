"""The HTTP adapter: FastAPI routes generated from the same registry, with MCP mounted at /mcp.

    POST /tools/{name}     body = the tool's input model, response = its result model; a long tool
                           streams progress lines first with Accept: application/x-ndjson, or runs as
                           a job with Prefer: respond-async (202, Location: /jobs/{id})
    GET  /jobs/{id}        a job's status, progress and, once done, its result or error envelope
    DELETE /jobs/{id}      cancel a job (eventually consistent: a finished job keeps its result)
    GET  /tools            every tool with its input/output schemas and annotations
    GET  /resources?uri=…  a stored resource (frames, cards, prompts, session status)
    GET  /health           liveness; /openapi.json and /docs come from FastAPI
    /mcp                   MCP over streamable HTTP (same registry, same sessions)

Errors use the one envelope of server/errors.py with HTTP statuses from core.errors (422 with the
field path for invalid input). A guard in front of everything enforces DNS-rebinding protection
(Host/Origin), the bearer token when one is configured, and the request-size limit.
"""

from __future__ import annotations

import inspect
import warnings
from collections.abc import AsyncIterator, Callable, Coroutine
from contextlib import asynccontextmanager
from typing import Any, Literal

import anyio
import anyio.to_thread
from fastapi import Body, FastAPI, Header, Path, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from fastapi.routing import APIRoute
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Route
from starlette.types import ASGIApp

from core.errors import Cancelled, InvalidInput, InvalidState, RoboHarnessError
from server.errors import envelope
from server.events import RETRY_MS, BoundedEventStore
from server.guard import MCP_PATH, Guard, principal_of, security_settings
from server.http_stream import NDJSON, cancel_on_disconnect, stream_line_schema, stream_tool, wants_stream
from server.jobs import Job, JobStore
from server.mcp_app import RoboHarnessMCP
from server.settings import Settings
from tools.context import HTTP_PRINCIPAL, ToolContext
from tools.registry import Tool, ToolOutput, ToolRegistry
from tools.resources import MIME_TYPES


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


class ErrorBody(BaseModel):
    code: str = Field(description="stable error code (core/errors.py), e.g. not_found, invalid_input")
    message: str = Field(description="what went wrong, for a person or an agent")
    field: str | None = Field(default=None, description="the argument at fault, as a dotted path")
    details: dict[str, Any] | None = Field(default=None, description="machine-readable specifics")


class ErrorEnvelope(BaseModel):
    """Every error the HTTP API returns, whatever the route and the status."""

    error: ErrorBody


def _errors(*statuses: int) -> dict[int | str, dict[str, Any]]:
    return {status: {"model": ErrorEnvelope, "description": ERROR_STATUSES[status]} for status in statuses}


ERROR_STATUSES = {
    400: "a request the HTTP parser cannot read (malformed request line or header): the parser's reason",
    401: "no valid bearer token", 403: "Origin not allowed (DNS-rebinding protection)",
    404: "unknown name (session, suite, task, policy, resource, …): the choices and the closest ones",
    405: "method not allowed", 409: "valid but not now: busy session, out of competence, no admissible target",
    413: "request body too large", 421: "Host not allowed (DNS-rebinding protection)",
    422: "invalid input: the field path and the reason", 429: "too many live sessions",
    500: "internal, store or simulation error (no trace; details in the server log)",
    503: "a remote policy could not be reached",
}
GUARD_ERRORS = (400, 401, 403, 413, 421, 500)
TOOL_ERRORS = (*GUARD_ERRORS, 404, 409, 422, 429, 503)


class JobView(BaseModel):
    """A background call (Prefer: respond-async): poll it every poll_interval_ms until it is done."""

    job_id: str = Field(description="the job's id (GET or DELETE /jobs/{job_id})")
    tool: str = Field(description="the tool it runs")
    status: Literal["working", "completed", "failed", "cancelled"] = Field(
        description="working until done; completed holds result or error (a tool error completes too)")
    status_message: str | None = Field(default=None, description="the latest progress message")
    progress: float | None = Field(default=None, description="progress so far (of total)")
    total: float | None = Field(default=None, description="progress total, when known")
    created_at: str = Field(description="ISO 8601 time the job was created")
    last_updated_at: str = Field(description="ISO 8601 time of its latest change")
    ttl_ms: int = Field(description="a finished job is forgotten this long after it ended")
    poll_interval_ms: int = Field(description="how often to poll")
    result: dict[str, Any] | None = Field(default=None, description="the tool's result, once completed")
    error: ErrorBody | None = Field(default=None, description="the error envelope's body, if it failed")
    error_status: int | None = Field(default=None, description="the HTTP status the error would have had")


def job_view(job: Job) -> JobView:
    out = JobView(**job.snapshot())
    if job.output is not None:
        out.result = job.output.data
    elif job.error is not None:
        env, status = envelope(job.error)
        out.error, out.error_status = ErrorBody(**env["error"]), status
    return out


def _job_response(job: Job, status: int = 200) -> JSONResponse:
    return JSONResponse(job_view(job).model_dump(mode="json"), status_code=status,
                        headers={"Location": f"/jobs/{job.job_id}"})


class ToolRoute(APIRoute):
    """``POST /tools/{name}``: FastAPI documents the tool's body and result models (OpenAPI), but the
    request is served by Tool.run (tools/registry.py), so it is validated, run, cancelled and encoded
    exactly as over MCP; FastAPI's own body validation never runs."""

    def __init__(self, t: Tool, context: ToolContext, jobs: JobStore):
        self._serve = _tool_handler(t, context, jobs)
        responses = _errors(*TOOL_ERRORS)
        if t.long_running:
            responses[202] = {"model": JobView, "description": "with Prefer: respond-async, the job running it"}
            line = stream_line_schema(t.result_model, ErrorBody.model_json_schema())
            responses[200] = {"content": {NDJSON: {"schema": line}},
                              "description": f"the tool's result; with Accept: {NDJSON}, progress lines first "
                                            "(server/http_stream.py), one JSON object per line, the last a result "
                                            "or an error"}
        super().__init__(f"/tools/{t.name}", _documented(t), methods=["POST"], response_model=t.result_model,
                         tags=[t.group], summary=t.description.splitlines()[0], description=t.description,
                         name=t.name, responses=responses)

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        return self._serve


def _documented(t: Tool) -> Callable[..., Any]:
    """A stand-in endpoint whose signature tells FastAPI the body model (for the OpenAPI document only)."""
    optional = all(not f.is_required() for f in t.input_model.model_fields.values())

    async def documented(body: Any) -> Any:  # never called: ToolRoute serves the request
        raise NotImplementedError

    default = Body(default=None) if optional else Body()
    annotation = (t.input_model | None) if optional else t.input_model
    params = [
        inspect.Parameter("body", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=default, annotation=annotation)
    ]
    if t.long_running:
        params.append(inspect.Parameter("prefer", inspect.Parameter.KEYWORD_ONLY, annotation=str | None, default=Header(
            # visible ASCII and spaces only: what an HTTP header can carry (a client generating values from the
            # schema must not be led to send a header the HTTP parser refuses before the app sees it)
            default=None, max_length=64, pattern=r"^[ -~]*$",
            description="respond-async: answer 202 with a job to poll (GET /jobs/{id}) "
                        "or cancel (DELETE) instead of holding the request open")))
    documented.__signature__ = inspect.Signature(params)  # type: ignore[attr-defined]
    documented.__name__ = f"tool_{t.name}"
    return documented


def _tool_handler(t: Tool, context: ToolContext, jobs: JobStore) -> Callable[[Request], Coroutine[Any, Any, Response]]:
    async def serve(request: Request) -> Response:
        who = _caller(request)
        try:
            arguments = await _arguments(request)
            if t.long_running and _respond_async(request):  # a job: 202 now, poll GET /jobs/{id}
                return _job_response(jobs.submit(t, arguments, who), 202)
            if t.long_running and wants_stream(request):  # progress as JSON lines, then the result
                return stream_tool(t, arguments, context, request, who)
            out = await (_until_disconnect(t, arguments, context, request, who) if t.long_running
                         else t.run(arguments, context, principal=who))
        except RoboHarnessError as exc:
            env, status = envelope(exc)
            return JSONResponse(env, status_code=status)
        return Response(out.text, media_type="application/json")

    return serve


def _respond_async(request: Request) -> bool:
    """RFC 7240's ``Prefer: respond-async`` (one of possibly several preferences)."""
    prefer = request.headers.get("prefer", "")
    return any(p.strip().split(";")[0].strip().lower() == "respond-async" for p in prefer.split(","))


async def _arguments(request: Request) -> bytes:
    """The raw JSON body: Tool.run parses and validates it (an empty body means every default)."""
    kind = request.headers.get("content-type", "application/json").split(";")[0].strip().lower()
    if kind and kind != "application/json" and not kind.endswith("+json"):
        raise InvalidInput(f"the request body must be JSON (content-type application/json), not {kind!r}",
                           field="(root)")
    return await request.body()


async def _until_disconnect(t: Tool, arguments: bytes, context: ToolContext, request: Request,
                            who: str) -> ToolOutput:
    """Tool.run for a long tool, cancelled when its HTTP client goes away (the handler stops at its next
    cancellation check and frees its session). Errors are caught inside the task group, so they leave it
    as themselves, never wrapped in an ExceptionGroup."""
    outcome: list[ToolOutput | RoboHarnessError] = []
    async with anyio.create_task_group() as tg:
        tg.start_soon(cancel_on_disconnect, request, tg.cancel_scope)
        try:
            outcome.append(await t.run(arguments, context, principal=who))
        except RoboHarnessError as exc:
            outcome.append(exc)
        tg.cancel_scope.cancel()
    if not outcome:
        raise Cancelled("the HTTP client went away")
    if isinstance(outcome[0], RoboHarnessError):
        raise outcome[0]
    return outcome[0]


class SessionListing(BaseModel):
    owner: str = Field(description="the client that started the session")
    session_id: str = Field(description="the session's id")
    suite: str = Field(description="suite of its task")
    task: str = Field(description="its task")
    steps: int = Field(description="control steps taken through tools")
    busy_with: str | None = Field(description="the call using it now, if any")


def _caller(request: Request) -> str:
    return principal_of(request.scope) or HTTP_PRINCIPAL


def create_app(mcp: RoboHarnessMCP, settings: Settings, host: str = "127.0.0.1") -> ASGIApp:
    registry: ToolRegistry = mcp.registry
    security = security_settings(settings, host)
    mcp_app = mcp.streamable_http_app(streamable_http_path=MCP_PATH, transport_security=security,
                                      max_request_body_size=settings.max_request_bytes, host=host,
                                      event_store=BoundedEventStore(), retry_interval=RETRY_MS)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        sessions = mcp.context.service("sessions")
        sessions.start_reaper()
        try:
            async with mcp.session_manager.run():
                yield
        finally:
            mcp.close()
            sessions.close_all()

    app = FastAPI(title="RoboHarness", version="0.1.0", lifespan=lifespan,
                  description="The RoboHarness tools as REST routes (the same registry as the MCP server at /mcp). "
                              "Errors: {\"error\": {code, message, field?, details?}}.")

    @app.exception_handler(RequestValidationError)
    async def invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [{"field": ".".join(str(p) for p in e["loc"] if p not in ("body", "query")) or "(root)",
                   "message": e["msg"], "type": e["type"]} for e in exc.errors()]
        first = errors[0] if errors else {"field": "(root)", "message": "invalid request"}
        err = InvalidInput(f"invalid argument {first['field']!r}: {first['message']}", field=first["field"],
                           details={"errors": errors})
        return JSONResponse({"error": err.to_dict()}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        code = {404: "not_found", 405: "method_not_allowed"}.get(exc.status_code, "invalid_request")
        return JSONResponse({"error": {"code": code, "message": str(exc.detail)}}, status_code=exc.status_code,
                            headers=exc.headers)

    @app.exception_handler(RoboHarnessError)
    async def known(request: Request, exc: RoboHarnessError) -> JSONResponse:
        env, status = envelope(exc)
        return JSONResponse(env, status_code=status)

    @app.exception_handler(Exception)
    async def unknown(request: Request, exc: Exception) -> JSONResponse:
        env, status = envelope(exc)
        return JSONResponse(env, status_code=status)

    @app.get("/health", tags=["server"], responses=_errors(400, 403, 421, 500))
    async def health() -> dict[str, Any]:
        return {"status": "ok", "tools": len(registry), "sessions": len(mcp.context.service("sessions"))}

    @app.get("/tools", tags=["server"], response_model=list[ToolInfo], responses=_errors(*GUARD_ERRORS))
    async def list_tools() -> list[ToolInfo]:
        return [_tool_info(t) for t in registry]

    @app.get("/resources", tags=["server"], responses={200: {"content": {mime: {} for mime in MIME_TYPES}},
                                                       **_errors(*GUARD_ERRORS, 404, 422)})
    async def read_resource(request: Request, uri: str = Query(max_length=512, description="roboharness:// URI",
                                                               )) -> Response:
        content, mime = await anyio.to_thread.run_sync(mcp.context.service("resources").read, uri, _caller(request))
        return Response(content=content, media_type=mime)

    if settings.admin_token is not None:
        @app.get("/admin/sessions", tags=["admin"], response_model=list[SessionListing],
                 responses=_errors(400, 401, 403, 421, 500))
        async def admin_sessions() -> list[SessionListing]:
            """Every live session of every client (the admin token only; off unless ROBOHARNESS_ADMIN_TOKEN)."""
            return [SessionListing(owner=owner, session_id=live.session_id, suite=live.task.suite,
                                   task=live.task.name, steps=live.steps, busy_with=live.busy_with)
                    for owner, live in mcp.context.service("sessions").sessions()]

    # One route for both methods, so a 405 here lists both in its Allow header.
    @app.api_route("/jobs/{job_id}", methods=["GET", "DELETE"], tags=["server"], response_model=JobView,
                   responses=_errors(*GUARD_ERRORS, 404, 405, 422))
    async def job(request: Request, job_id: str = Path(max_length=128)) -> JSONResponse:
        """GET: a background call's status, and once done its result (or error envelope). DELETE: ask it to
        stop (at its next check; a call that finished meanwhile keeps its result)."""
        who = _caller(request)
        return _job_response(mcp.jobs.cancel(job_id, who) if request.method == "DELETE" else mcp.jobs.get(job_id, who))

    for t in registry:
        app.router.routes.append(ToolRoute(t, mcp.context, mcp.jobs))

    def openapi() -> dict[str, Any]:
        """FastAPI's document, with an operationId of its own for each method of a route that serves several
        (FastAPI gives them all one, which OpenAPI forbids and client generators trip on)."""
        if app.openapi_schema is not None:
            return app.openapi_schema
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", "Duplicate Operation ID", UserWarning)
            schema = FastAPI.openapi(app)
        for route in app.routes:
            if isinstance(route, APIRoute) and route.include_in_schema and len(route.methods or ()) > 1:
                for method in route.methods or ():
                    schema["paths"][route.path_format][method.lower()]["operationId"] = f"{method.lower()}_{route.name}"
        return schema

    app.openapi = openapi  # type: ignore[method-assign]

    @app.post("/tools/{name}", tags=["server"], include_in_schema=False)
    async def unknown_tool(name: str) -> JSONResponse:
        registry.get(name)  # UnknownTool, with the closest names
        raise InvalidState("use the tool's own route")  # unreachable: real tools match first

    app.router.routes.extend(mcp_app.routes)
    direct = {r.path: r.app for r in mcp_app.routes if isinstance(r, Route) and r.path == MCP_PATH}
    return Guard(app, settings, security, direct)
