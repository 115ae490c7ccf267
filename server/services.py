"""Composition root: the services a ToolContext hands to handlers, built lazily from the settings.

Each service is created on first use, so a server answering list_suites never imports torch, faiss or
LIBERO. Services written in other packages are named here as ``"module:function"`` (a zero-argument
factory) and imported inside the factory, so a missing module fails only when a tool needs it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from core.paths import data_home
from server.settings import Settings
from server.warm_up import warm_up
from sim.fake import SUITE, FakeBackend
from sim.suites import installed_suites
from tools.context import ToolContext
from tools.resources import STATUS_PATTERN, ResourceRef, ResourceStore, session_of, status_uri
from tools.session_tools import session_status
from tools.sessions import SessionManager

# name -> "module:function" (called with no arguments). Owners of those modules: keep the name stable.
EXTERNAL_SERVICES: dict[str, str] = {
    "memory": "memory_store.service:open_default_memory",
    "cards": "policies.cards:open_default_cards",
    "params": "core.params:open_default_params",
    "policies": "policies.registry:open_default_policies",
}


def _import_factory(spec: str) -> Callable[[], Any]:
    def build() -> Any:
        module, func = spec.split(":")
        return getattr(importlib.import_module(module), func)()

    return build


def make_sessions(settings: Settings) -> SessionManager:
    mgr = SessionManager(settings.max_sessions, settings.idle_timeout_s, busy_wait_s=settings.busy_wait_s,
                         suites=installed_suites())
    if settings.fake_sim:
        mgr.register_backend(SUITE, FakeBackend())
    return mgr


def make_resources(settings: Settings) -> ResourceStore:
    return ResourceStore(settings.resources_dir or data_home() / "resources")


def build_context(settings: Settings, overrides: dict[str, Callable[[], Any]] | None = None) -> ToolContext:
    """The shared context of one server process: both transports use the same instance."""
    factories: dict[str, Callable[[], Any]] = {name: _import_factory(spec) for name, spec in EXTERNAL_SERVICES.items()}
    factories["settings"] = lambda: settings
    factories["sessions"] = lambda: make_sessions(settings)
    factories["resources"] = lambda: make_resources(settings)
    if settings.warm_up:
        factories["warm_up"] = warm_up  # the bench waits on it; started here, in the background
    factories.update(overrides or {})
    ctx = ToolContext(factories, views={"sessions": lambda mgr, principal: mgr.view(principal)})
    wire(ctx)
    if settings.warm_up:
        ctx.service("warm_up")
    return ctx


def wire(ctx: ToolContext) -> None:
    """Connect sessions to resources: a live status resource per session, updated on every change, and
    every session-scoped resource visible to the session's owner only."""
    sessions: SessionManager = ctx.service("sessions")
    resources: ResourceStore = ctx.service("resources")

    def listing(principal: str) -> list[ResourceRef]:
        return [ResourceRef(uri=status_uri(sid), mime_type="application/json", name=f"{sid} status", size_bytes=0,
                            description=f"live status of session {sid} (subscribe for updates)")
                for sid in sessions.live_ids(principal)]

    def visible(principal: str, uri: str) -> bool:
        sid = session_of(uri)
        return sid is None or sessions.owner_of(sid) == principal

    resources.provide(STATUS_PATTERN, lambda m: session_status(sessions, m.group(1)), "application/json", listing)
    resources.restrict(visible)
    sessions.on_change(lambda sid, event: resources.notify_changed(status_uri(sid)))
