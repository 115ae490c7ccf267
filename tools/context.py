"""What a handler gets besides its input: the services of the server, and progress/cancellation hooks.

Handlers are synchronous and run in a worker thread; ``report_progress`` and ``check_cancelled`` are
safe to call from there. Services are created lazily by the composition root (server/), so a light
tool never pays for torch, LIBERO or faiss.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from core.errors import Cancelled


@dataclass
class ToolContext:
    # name -> zero-argument factory; the composition root fills it, `service()` caches instances.
    factories: dict[str, Callable[[], Any]] = field(default_factory=dict)
    progress: Callable[[float, float | None, str | None], None] | None = None
    cancelled: Callable[[], bool] | None = None
    _instances: dict[str, Any] = field(default_factory=dict)

    def service(self, name: str) -> Any:
        """A shared service by name: 'sessions', 'memory', 'cards', 'params', 'resources', 'policies'."""
        if name not in self._instances:
            if name not in self.factories:
                raise KeyError(f"no service {name!r} configured; have {sorted(self.factories)}")
            self._instances[name] = self.factories[name]()
        return self._instances[name]

    def report_progress(self, done: float, total: float | None = None, message: str | None = None) -> None:
        if self.progress is not None:
            self.progress(done, total, message)

    def check_cancelled(self) -> None:
        if self.cancelled is not None and self.cancelled():
            raise Cancelled("the caller cancelled this tool call")

    def child(self, progress: Callable[[float, float | None, str | None], None] | None,
              cancelled: Callable[[], bool] | None) -> ToolContext:
        """A per-call view sharing the services but with its own progress/cancellation hooks."""
        return ToolContext(self.factories, progress, cancelled, self._instances)
