"""Which starts the lab learns from and which it measures on: all of them dev (core.split), and never
the same ones, so a measured row is on layouts its policy's demonstrations did not start from.

    LIBERO tasks     demonstrations from dev initial states 0-19 (cycled by attempt);
                     measurements (card rows, the capability matrix) from 24, 23, ..., 20 (cycled).
    sampled suites   demonstration layouts from dev seeds 0-499; measurements from seeds 500, 501, ...

A start is ``{"seed": s, "init_state": k}`` as ``SimSession.reset`` takes it. With a fixed initial
state the seed only draws perception noise and scene set-up; without one it places the layout.
"""

from __future__ import annotations

from typing import Any

from core.split import SAMPLED_TEST_START, assert_dev_starts, libero_states

DEMO_STATES: tuple[int, ...] = tuple(libero_states("dev")[:20])
MEASURE_STATES: tuple[int, ...] = tuple(libero_states("dev")[20:])
DEMO_SEEDS = range(0, SAMPLED_TEST_START // 2)
MEASURE_SEED0 = SAMPLED_TEST_START // 2


def demo_start(attempt: int, draw: int, n_init: int) -> dict[str, Any]:
    """The start of a demonstration's ``attempt``-th try; ``draw`` is the spec's random draw for it (any
    non-negative integer), ``n_init`` the task's number of fixed initial states (0: sampled layouts)."""
    start: dict[str, Any]
    if n_init:
        states = [k for k in DEMO_STATES if k < n_init]
        start = {"seed": int(draw), "init_state": states[attempt % len(states)]}
    else:
        start = {"seed": DEMO_SEEDS[int(draw) % len(DEMO_SEEDS)], "init_state": None}
    assert_dev_starts([(start["seed"], start["init_state"])], "demonstrations")
    return start


def measure_start(i: int, n_init: int, seed0: int = MEASURE_SEED0) -> dict[str, Any]:
    """The start of a measurement's ``i``-th episode: a seed from ``seed0`` on and, for a task with fixed
    initial states, the dev states held out from the demonstrations, counted down."""
    states = [k for k in MEASURE_STATES if k < n_init]
    start: dict[str, Any] = {"seed": seed0 + i, "init_state": states[::-1][i % len(states)] if states else None}
    assert_dev_starts([(start["seed"], start["init_state"])], "measurements that feed a card or a default")
    return start
