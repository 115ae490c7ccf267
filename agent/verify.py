"""End-of-plan verification: which finished subtasks has a later rollout undone?

A subtask's success is checked right after it runs; later policies can still undo it (a failed
pick-and-place near the cabinet pushes an opened drawer half shut). Before ending the episode the
agent re-describes the scene and redoes what perception plainly says is undone. Only relations the
scene description states unambiguously count: a drawer's or appliance's open/closed/on/off state,
and which region an object is inside. "On" relations are left alone — the description names what an
object rests on (another object, a table zone), which need not be the name the plan used for the
target, and redoing a subtask that was in fact fine would only disturb the scene.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from agent.grounding import Scene
from agent.vocabulary import CLOSED, OFF, ON, OPEN, REGION_CLOSED

_STATE_AFTER = {"open": OPEN, "close": CLOSED, "turn_on": ON, "turn_off": OFF}  # skill -> the state it leaves


def undone(subtasks: Sequence[Any], scene: Scene) -> list[tuple[int, str]]:
    """(index, why) of each succeeded subtask whose effect perception no longer shows, in plan order.

    ``subtasks`` are outcomes with ``skill``, ``obj``, ``target`` and ``success`` (SubtaskOutcome)."""
    out: list[tuple[int, str]] = []
    for k, s in enumerate(subtasks):
        if not s.success:
            continue
        if any(later.success and later.obj == s.obj for later in subtasks[k + 1:]):
            continue  # a later subtask acted on the same thing (closed the drawer this one opened): its effect counts
        want = _STATE_AFTER.get(s.skill)
        if want is not None:
            now = scene.articulated.get(s.obj)
            if now is not None and now != want:
                out.append((k, f"{s.obj} is {now} again"))
        elif s.skill == "pick_place_in" and s.target:
            obj, region = scene.objects.get(s.obj), scene.regions.get(s.target)
            if region is not None and region.state == REGION_CLOSED:
                continue  # closed on purpose later in the plan (or not): nothing to redo through a shut drawer
            if obj is not None and obj.inside != s.target:
                out.append((k, f"{s.obj} is no longer inside {s.target} ({obj.inside or 'outside any region'})"))
    return out
