"""Where an episode's time goes, by phase: opt-in accounting read by ``roboharness bench episode``.

    from core import phases

    with phases.timed("sim_step"):
        env.step(action)

    phases.enable()
    ...                      # run an episode
    phases.totals()          # {"sim_step": (seconds, count), "perception": (...), ...}

Off by default, and then ``timed`` returns one shared no-op context: the product pays an attribute
check per phase. Time is *exclusive*: a phase that runs inside another (a frame rendered while a
memory node is recorded, a goal check inside a policy's planning) counts for itself only, so the
phases of one tool call add up to at most its duration. The nesting is tracked per thread (tool
handlers run in worker threads); the totals are shared by all threads.

One phase is *whole*: ``film``, the frames a filmed session draws for its video. Nothing an episode decides
reads them, so their cost is an artefact's and is kept apart as one figure: what runs inside a film frame
(its render, its perception) counts for the film, not for itself.
"""

from __future__ import annotations

import contextlib
import threading
import time
from typing import Any

# What one control step of a tool call can spend its time on (the breakdown the benchmark prints).
PHASES: tuple[str, ...] = ("policy", "safety", "sim_step", "perception", "goal_check", "render", "recording",
                           "memory_write", "film")
WHOLE = frozenset({"film"})  # phases that count everything nested in them as their own
_KNOWN = frozenset(PHASES)
_NULL = contextlib.nullcontext()
_lock = threading.Lock()
_local = threading.local()
_totals: dict[str, list[float]] = {}  # phase -> [exclusive seconds, count]
_enabled = False


class _Timer:
    __slots__ = ("child", "name", "t0")

    def __init__(self, name: str) -> None:
        self.name = name
        self.child = 0.0  # seconds spent in phases nested inside this one
        self.t0 = 0.0

    def __enter__(self) -> _Timer:
        _stack().append(self)
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        dt = time.perf_counter() - self.t0
        stack = _stack()
        stack.pop()
        if stack:
            stack[-1].child += dt
        with _lock:
            acc = _totals.setdefault(self.name, [0.0, 0])
            acc[0] += dt - self.child
            acc[1] += 1


def _stack() -> list[_Timer]:
    stack = getattr(_local, "stack", None)
    if stack is None:
        stack = _local.stack = []
    return stack


def timed(name: str) -> Any:
    """A context manager that adds the time spent in it to phase ``name`` (one of PHASES) while
    accounting is enabled, and does nothing otherwise."""
    if not _enabled:
        return _NULL
    if name not in _KNOWN:
        raise ValueError(f"unknown phase {name!r}; one of {', '.join(PHASES)}")
    stack = _stack()
    if stack and stack[-1].name in WHOLE:
        return _NULL
    return _Timer(name)


def enable() -> None:
    """Start accounting (totals keep what was counted before: ``reset`` clears them)."""
    global _enabled
    _enabled = True


def disable() -> None:
    global _enabled
    _enabled = False


def enabled() -> bool:
    return _enabled


def reset() -> None:
    with _lock:
        _totals.clear()


def totals() -> dict[str, tuple[float, int]]:
    """Exclusive seconds and entry count of every phase counted so far."""
    with _lock:
        return {name: (acc[0], int(acc[1])) for name, acc in _totals.items()}


def since(before: dict[str, tuple[float, int]]) -> dict[str, tuple[float, int]]:
    """What was counted after ``before`` (an earlier ``totals()``), phases with nothing counted left out."""
    out = {}
    for name, (seconds, count) in totals().items():
        s0, c0 = before.get(name, (0.0, 0))
        if count > c0:
            out[name] = (seconds - s0, count - c0)
    return out
