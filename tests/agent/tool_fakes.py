"""A client that answers the agent's tool calls in the shapes the real tools return: the scene
description it is given, and the next of a list of run results for everything else (a ToolCallError in
the list is raised, as the real client raises a tool's error)."""

from __future__ import annotations

from typing import Any

from agent.client import ToolCallError, Trace


class FakeTools:
    def __init__(self, runs: list[Any], scene: dict[str, Any]):
        self.runs = list(runs)
        self.scene = scene
        self.calls: list[tuple[str, dict[str, Any]]] = []
        self.trace = Trace(seed=0)

    async def call(self, tool: str, args: dict[str, Any], note: str = "") -> dict[str, Any]:
        self.calls.append((tool, args))
        if tool == "describe_scene":
            return self.scene
        answer = self.runs.pop(0)
        if isinstance(answer, ToolCallError):
            raise answer
        return answer
