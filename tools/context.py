"""What a handler gets besides its input: the services of the server, progress/cancellation hooks, and
the principal the call comes from.

Handlers are synchronous and run in a worker thread; ``report_progress`` and ``check_cancelled`` are
safe to call from there. Services are created lazily by the composition root (server/), so a light
tool never pays for torch, LIBERO or faiss.

A principal names a client as far as ownership goes (its sessions, its jobs): the bearer token an
HTTP request carried (``token`` or ``token:<name>``), ``http`` on a server without tokens (loopback
only), or ``local`` for stdio and in-process clients (whoever runs the server process). A per-call
context with a principal hands out its *view* of a service where the composition root registered one
(``views``): the session manager narrowed to that client's sessions. The root context has no principal
and sees everything (the lab, the server's own bookkeeping).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from core.errors import Cancelled

ANYONE = ""  # no principal: the server's own view (a client never gets it)
LOCAL_PRINCIPAL = "local"
HTTP_PRINCIPAL = "http"


@dataclass
class ToolContext:
    # name -> zero-argument factory; the composition root fills it, `service()` caches instances.
    factories: dict[str, Callable[[], Any]] = field(default_factory=dict)
    progress: Callable[[float, float | None, str | None], None] | None = None
    cancelled: Callable[[], bool] | None = None
    _instances: dict[str, Any] = field(default_factory=dict)
    principal: str = ANYONE
    # name -> (instance, principal) -> the instance as that principal may use it
    views: dict[str, Callable[[Any, str], Any]] = field(default_factory=dict)

    def service(self, name: str) -> Any:
        """A shared service by name: 'sessions', 'memory', 'cards', 'params', 'resources', 'policies'."""
        if name not in self._instances:
            if name not in self.factories:
                raise KeyError(f"no service {name!r} configured; have {sorted(self.factories)}")
            self._instances[name] = self.factories[name]()
        instance = self._instances[name]
        view = self.views.get(name) if self.principal != ANYONE else None
        return instance if view is None else view(instance, self.principal)

    def report_progress(self, done: float, total: float | None = None, message: str | None = None) -> None:
        if self.progress is not None:
            self.progress(done, total, message)

    def check_cancelled(self) -> None:
        if self.cancelled is not None and self.cancelled():
            raise Cancelled("the caller cancelled this tool call")

    def child(self, progress: Callable[[float, float | None, str | None], None] | None,
              cancelled: Callable[[], bool] | None, principal: str | None = None) -> ToolContext:
        """A per-call view sharing the services but with its own progress/cancellation hooks (and the
        caller's principal; None keeps this context's)."""
        return ToolContext(self.factories, progress, cancelled, self._instances,
                           self.principal if principal is None else principal, self.views)
