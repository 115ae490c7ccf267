"""The composition root: every service a tool asks for is configured and its factory exists."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

from server.services import EXTERNAL_SERVICES, build_context
from server.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


def test_every_service_named_by_a_tool_is_configured(tmp_path):
    ctx = build_context(Settings(fake_sim=True, resources_dir=tmp_path))
    asked = set()
    for path in (ROOT / "tools").rglob("*.py"):
        asked |= set(re.findall(r"service\(\"([a-z_]+)\"\)", path.read_text()))
    assert asked <= set(ctx.factories), sorted(asked - set(ctx.factories))


def test_external_factories_are_importable_callables():
    for name, spec in EXTERNAL_SERVICES.items():
        module, func = spec.split(":")
        assert callable(getattr(importlib.import_module(module), func)), name


def test_services_are_built_lazily_and_shared(tmp_path):
    ctx = build_context(Settings(fake_sim=True, resources_dir=tmp_path))
    assert "memory" not in ctx._instances  # nothing heavy at start-up
    child = ctx.child(None, None)
    assert child.service("sessions") is ctx.service("sessions")
