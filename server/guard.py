"""The HTTP guard: ASGI middleware in front of every route (the REST API and MCP at /mcp).

In order: DNS-rebinding protection (Host and Origin against an allow-list; a wildcard port matches
digits only), the bearer token (which also names the request's *principal*: the client its sessions
belong to), the admin token on /admin/, and the request-size limit (declared, and counted as the body
arrives). The principal travels in the ASGI scope's state (``principal_of``), for the tool routes and
for the MCP adapter alike.
"""

from __future__ import annotations

import hmac
from typing import Any

from fastapi.responses import JSONResponse
from mcp.server.transport_security import TransportSecuritySettings
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from core.errors import RequestTooLarge
from server.errors import envelope
from server.settings import Settings, is_loopback
from tools.context import HTTP_PRINCIPAL

MCP_PATH = "/mcp"
ADMIN_PREFIX = "/admin/"
PRINCIPAL_KEY = "roboharness.principal"
ADMIN_KEY = "roboharness.admin"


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


def allowed(value: str, patterns: list[str]) -> bool:
    """Exact match, or ``base:*`` with a port of digits after the colon: ``http://127.0.0.1:*`` admits
    ``http://127.0.0.1:8765`` but never ``http://127.0.0.1:8765.evil.example``."""
    for pattern in patterns:
        if value == pattern:
            return True
        if pattern.endswith(":*"):
            base = pattern[:-1]
            port = value[len(base):]
            if value.startswith(base) and port.isdigit() and len(port) <= 5:
                return True
    return False


def principal_of(scope: Scope) -> str | None:
    """The principal the guard established for this request (None outside the guard)."""
    principal = scope.get("state", {}).get(PRINCIPAL_KEY)
    return principal if isinstance(principal, str) else None


def _error(status: int, code: str, message: str) -> JSONResponse:
    return JSONResponse({"error": {"code": code, "message": message}}, status_code=status)


class Guard:
    OPEN_PATHS = ("/health",)

    def __init__(self, app: ASGIApp, settings: Settings, security: TransportSecuritySettings,
                 direct: dict[str, ASGIApp] | None = None):
        self.app = app
        self.tokens = settings.client_tokens()  # principal -> token
        self.admin_token = settings.admin_token.get_secret_value() if settings.admin_token else None
        self.max_bytes = settings.max_request_bytes
        self.security = security
        # Exact paths served by their ASGI app straight after the checks (the MCP endpoint): FastAPI's
        # middleware stack and a match against every tool route cost ~80 µs a request, which is ~4% of
        # an MCP round trip; the routes stay in the FastAPI app too, for anything else that reaches it.
        self.direct = dict(direct or {})

    def _principal(self, authorization: str) -> str | None:
        """The principal whose token the request bears; every token is compared (no early exit)."""
        given = authorization[7:].encode() if authorization.startswith("Bearer ") else b""
        found = None
        for principal, token in self.tokens.items():
            if hmac.compare_digest(given, token.encode()):
                found = principal
        return found

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        host, origin = headers.get("host"), headers.get("origin")
        if not host or not allowed(host, self.security.allowed_hosts):
            await _error(421, "invalid_host", "Host header not allowed (DNS-rebinding protection)")(
                scope, receive, send
            )
            return
        if origin and not allowed(origin, self.security.allowed_origins):
            await _error(403, "invalid_origin", "Origin not allowed (DNS-rebinding protection)")(scope, receive, send)
            return
        state: dict[str, Any] = scope.setdefault("state", {})
        authorization = headers.get("authorization", "")
        path = scope["path"]
        if path.startswith(ADMIN_PREFIX):
            if self.admin_token is None:
                await _error(404, "not_found", "no admin interface: the server was started without "
                                               "ROBOHARNESS_ADMIN_TOKEN")(scope, receive, send)
                return
            if not hmac.compare_digest(authorization.encode(), f"Bearer {self.admin_token}".encode()):
                await self._unauthorized("the admin token is required", scope, receive, send)
                return
            state[ADMIN_KEY] = True
        elif self.tokens and path not in self.OPEN_PATHS:
            principal = self._principal(authorization)
            if principal is None:
                await self._unauthorized("a valid bearer token is required (Authorization: Bearer …)",
                                         scope, receive, send)
                return
            state[PRINCIPAL_KEY] = principal
        else:
            state[PRINCIPAL_KEY] = HTTP_PRINCIPAL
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

        direct = self.direct.get(path)
        if direct is not None:
            await self._direct(direct, scope, receive, limited, send)
            return
        try:
            await self.app(scope, limited, send)
        except RequestTooLarge:
            await self._too_large(scope, receive, send)

    async def _unauthorized(self, message: str, scope: Scope, receive: Receive, send: Send) -> None:
        resp = _error(401, "unauthorized", message)
        resp.headers["WWW-Authenticate"] = "Bearer"
        await resp(scope, receive, send)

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
