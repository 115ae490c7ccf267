"""The list of tool modules. Each module exposes ``TOOLS: list[Tool]``. Add new modules here."""

from __future__ import annotations

import importlib

from tools.registry import ToolRegistry

TOOL_MODULES: tuple[str, ...] = (
    "tools.session_tools",
    "tools.policy_tools",
    "tools.bridge_tools",
    "tools.understanding.tools",
    "tools.card_tools",
    "tools.evolution.tools",
    "tools.memory_tools",
    "tools.safety_tools",
)


def build_registry(modules: tuple[str, ...] = TOOL_MODULES) -> ToolRegistry:
    registry = ToolRegistry()
    for module in modules:
        for t in importlib.import_module(module).TOOLS:
            registry.add(t)
    return registry
