"""Soft resets of LIBERO envs (one compiled model reused across episodes) without state leaking in."""

from __future__ import annotations

from typing import Any


def restore_fixture_frames(env: Any) -> None:
    """Put every fixture's root body back at the origin, unrotated, before a *soft* reset.

    Why: LIBERO's samplers for objects that start on or in a fixture's site (``On bowl
    wooden_cabinet_1_top_side``, ``In bowl wooden_cabinet_1_top_region``, ``On bowl
    flat_stove_1_cook_region``) add the site's *current* world position, rotated by the fixture's
    new yaw, to the fixture's new position. That is right only while the fixture still sits at the
    origin of a freshly compiled model, i.e. with LIBERO's default ``hard_reset=True``. With
    ``hard_reset=False`` the site still carries the previous episode's placement, so the bowl
    lands elsewhere (on the table instead of in the drawer) and the same seed stops giving the
    same poses. Call this right before ``env.reset()``; it accepts LIBERO's wrapper or its env.
    """
    inner = getattr(env, "env", env)
    model = inner.sim.model._model
    for name, fixture in inner.fixtures_dict.items():
        if name == inner.workspace_name:  # the table is part of the arena, never re-placed
            continue
        body = model.body(fixture.root_body).id
        model.body_pos[body] = 0.0
        model.body_quat[body] = (1.0, 0.0, 0.0, 0.0)
