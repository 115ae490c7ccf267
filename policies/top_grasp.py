"""Where a top-down Panda grasp holds a box-like object: the rule shared by the privileged expert (true
geometry) and TAMP object types derived from a perceived box (tools/evolution/trigger.type_from_shape)."""

from __future__ import annotations

HAND_SPAN = 0.075  # widest thing the fingers close around, with a margin (m)
TALL = 0.12  # objects taller than this (m) are held near the top of the body, not at its middle


def top_grasp_depth(height: float) -> float:
    """How far below the object's top the grip site closes: 4 cm on tall things, else 2.5 cm, at most
    half the height of flat ones."""
    return 0.04 if height > TALL else min(0.025, 0.5 * height)
