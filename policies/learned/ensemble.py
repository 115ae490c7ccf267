"""ACT's temporal ensemble: a step's action from every chunk predicted so far that still covers it.

Each prediction is a chunk of actions for the next ``len(chunk)`` steps; at step t the live chunks
are averaged at their offsets, the older predictions weighing exp(decay) more per step of age, which
smooths the hand's motion across replanning. The gripper is then set to fully open or closed."""

from __future__ import annotations

import numpy as np

Pending = list[tuple[int, np.ndarray]]  # (step predicted at, chunk of shape (chunk, 7))


def ensemble_step(pending: Pending, t: int, chunk: np.ndarray, decay: float) -> tuple[np.ndarray, Pending]:
    """The action for step ``t`` once ``chunk`` is predicted at it, and the chunks still live after it."""
    live = [(t0, c) for t0, c in [*pending, (t, chunk)] if t - t0 < len(chunk)]
    num, den = np.zeros(chunk.shape[1]), 0.0
    for t0, c in live:
        age = t - t0
        wgt = float(np.exp(-decay * (len(live) - 1 - age)))
        num += wgt * c[age]
        den += wgt
    action = num / den
    action[6] = 1.0 if action[6] > 0.0 else -1.0
    return np.clip(action, -1.0, 1.0), live
