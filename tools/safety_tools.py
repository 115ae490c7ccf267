"""Safety tools: the emergency stop. Every safety filter honours the flag: while it is set each action
becomes a hold and any running policy ends with failure_reason "emergency_stop"."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from policies.safety import EMERGENCY_STOP
from tools.registry import tool


class StopInput(BaseModel):
    reason: str = Field("", max_length=300, description="why (kept in the server log)")


class StopResult(BaseModel):
    stopped: bool = Field(description="whether the emergency stop is engaged now")
    message: str = Field(description="what happened")


@tool("emergency_stop", "safety", StopInput, StopResult, destructive=True, idempotent=True)
def emergency_stop(inp: StopInput, ctx: Any) -> StopResult:
    """Stop the robot in every session at once: running policies hold still and end with
    failure_reason "emergency_stop"; later runs hold too until `release_emergency_stop` is called.
    It takes no session lock, so it works while a long tool is running."""
    import logging


    EMERGENCY_STOP.set()
    logging.getLogger("roboharness.safety").warning("emergency stop engaged: %s", inp.reason or "(no reason)")
    return StopResult(stopped=True, message="emergency stop engaged; every action is now a hold")


@tool("release_emergency_stop", "safety", StopInput, StopResult, idempotent=True)
def release_emergency_stop(inp: StopInput, ctx: Any) -> StopResult:
    """Release the emergency stop so policies can act again. Check the scene first (describe_scene)."""

    EMERGENCY_STOP.clear()
    return StopResult(stopped=False, message="emergency stop released")


TOOLS = [emergency_stop, release_emergency_stop]
