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


def build_registry(modules: tuple[str, ...] = TOOL_MODULES, *, evaluation: bool = False) -> ToolRegistry:
    """Every module's ``TOOLS``; with ``evaluation``, also its ``EVALUATOR_TOOLS`` (the task's hidden goal,
    for a harness scoring an episode: never offered to an agent that plans)."""
    registry = ToolRegistry()
    for module in modules:
        mod = importlib.import_module(module)
        for t in [*mod.TOOLS, *(getattr(mod, "EVALUATOR_TOOLS", []) if evaluation else [])]:
            registry.add(t)
    return registry
