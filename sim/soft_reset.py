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


# LIBERO samples a "closed" drawer anywhere in [0, +5 mm] (pushed in; open is negative); beyond
# about 2 mm the top drawer of the kitchen cabinet sits 1-2 mm into the cabinet base and no pull frees
# it (the grasp slips off the
# handle: measured, the expert opened it on 1 of 4 seeds from the sampled start). A closed drawer in
# the roboharness_lh scenes is therefore seated at most this far in: still closed for LIBERO's Close
# predicate, and openable as a real closed drawer is.
SEATED_DRAWER_MAX_DEPTH = 0.0015
_CLOSED_BAND = 0.006  # joint values this close to 0 are LIBERO's sampled closed drawers


def seat_closed_drawers(env: Any) -> list[str]:
    """Clamp every closed cabinet drawer's slide joint to at most SEATED_DRAWER_MAX_DEPTH pushed in;
    returns the joints changed. Open drawers (negative, below -0.14 when LIBERO's Open holds) are left
    alone."""
    inner = getattr(env, "env", env)
    model, data = inner.sim.model._model, inner.sim.data._data
    changed = []
    for j in range(model.njnt):
        name = model.joint(j).name
        if "cabinet" not in name or not name.endswith("_level"):
            continue
        adr = model.jnt_qposadr[j]
        value = float(data.qpos[adr])
        if SEATED_DRAWER_MAX_DEPTH < value < _CLOSED_BAND:
            data.qpos[adr] = SEATED_DRAWER_MAX_DEPTH
            data.qvel[model.jnt_dofadr[j]] = 0.0
            changed.append(name)
    if changed:
        inner.sim.forward()
    return changed
