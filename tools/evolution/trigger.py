"""Persistent failure: the trigger of evolution (paper §3.3: "only when the system encounters
persistent execution failures rather than after every rollout").

A failure is persistent when the same subtask (policy × skill × object category) in the same
context (perturbation) has failed at least N times since it last succeeded. The history handed to
the agent is those trajectories from memory, newest first, with their failure evidence.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidState
from policies.tamp.knowledge import FixtureType
from policies.tamp.problem import yaw_of
from policies.top_grasp import HAND_SPAN, top_grasp_depth
from tools.evolution.manager import Mechanism


def category_of(name: str) -> str:
    head, _, tail = name.rpartition("_")
    return head if tail.isdigit() and head else name


@dataclass(frozen=True)
class FailureReport:
    persistent: bool
    failures_since_success: int
    threshold: int
    history: list[dict[str, Any]]
    suggestions: list[tuple[Mechanism, str]]  # (mechanism that fits, why and with which tool)


def _matches(traj: Any, obj_category: str | None, perturbation: str | None) -> bool:
    ctx = traj.context or {}
    if obj_category is not None:
        objs = [category_of(o) for o in ctx.get("objects", [])[:1]]
        if obj_category not in objs:
            return False
    if perturbation is not None and ctx.get("perturbation", "none") != perturbation:
        return False
    return True


def failure_report(memory: Any, policy: str, skill: str, obj_category: str | None, perturbation: str | None,
                   threshold: int, limit: int = 200) -> FailureReport:
    trajs = [t for t in memory.list_trajectories(policy=policy, skill=skill, is_bridge=False, limit=limit)
             if _matches(t, obj_category, perturbation)]
    streak: list[Any] = []
    for t in trajs:  # newest first
        if t.success:
            break
        streak.append(t)
    history = []
    for t in streak[:10]:
        _, nodes = memory.get_trajectory(t.id)
        final = nodes[-1].robot_state if nodes else None
        history.append({"trajectory_id": t.id, "instruction": t.instruction, "context": t.context,
                        "steps": t.n_nodes, "duration_s": t.duration_s,
                        "final_gripper_width": float(np.sum(final[14:16])) if final is not None else None,
                        "final_eef_position": [round(float(v), 4) for v in final[7:10]] if final is not None else None})
    suggestions: list[tuple[Mechanism, str]] = []
    if len(streak) >= threshold:
        widths = [h["final_gripper_width"] for h in history if h["final_gripper_width"] is not None]
        if widths and max(widths) < 0.004:
            suggestions.append(("policy_adaptation.grasp", "gripper closed on nothing at the end: the grasp missed "
                                "— adapt the grasp (adapt_policy kind=grasp) or reroute"))
        suggestions.append(("parameter_tuning", "tune a parameter by direction (tune_parameter) if a threshold or "
                            "offset is involved"))
        suggestions.append(("harness_refinement", "add a routing rule preferring another policy in this context "
                            "(propose_routing_rule)"))
        suggestions.append(("metadata_update", "update the card's metadata so routing knows this boundary "
                            "(update_policy_metadata)"))
    return FailureReport(len(streak) >= threshold, len(streak), threshold, history, suggestions)


ROUND = 0.015  # a box whose two horizontal sides differ by less than this is taken for a round object
RIM_INSET = 0.0065  # a rim grasp straddles the wall this far in from the round object's edge (bowls: 6.5 mm)
RIM_BELOW_TOP = 0.012  # and closes this far below its top
# rim points to try, in order (world frame about the object's origin): the robot side, the sides, diagonals, far side
RIM_TURNS = (0.0, round(np.pi / 2, 4), round(-np.pi / 2, 4), round(np.pi / 4, 4), round(-np.pi / 4, 4), round(np.pi, 4))


def _half_turn_mean(angles: list[float]) -> float:
    """Mean of grasp yaws, which repeat every pi (a parallel gripper is symmetric): doubled-angle mean."""
    a = 2.0 * np.asarray(angles, float)
    return float(np.arctan2(np.sin(a).mean(), np.cos(a).mean()) / 2.0)


SPREAD_TOL = 0.01  # m: grasp offsets scattered less than this agree in any frame (a box held at its centre)


def _spread(samples: list[tuple[NDArray[np.float64], float]]) -> float:
    """How far the grasp offsets scatter in the horizontal plane: median distance to their median (m)."""
    d = np.stack([o for o, _ in samples])[:, :2]
    return float(np.median(np.linalg.norm(d - np.median(d, axis=0), axis=1)))


def is_round(box: Any) -> bool:
    """A perceived box wider than the hand both ways whose horizontal sides are about equal: a bowl, a ramekin."""

    ext = np.asarray(box[1], float) - np.asarray(box[0], float)
    return bool(min(ext[0], ext[1]) > HAND_SPAN and abs(float(ext[0] - ext[1])) < ROUND)


def _in_frame(d: NDArray[np.float64], yaw: float) -> NDArray[np.float64]:
    """A world offset ``d`` (x, y, z) in the frame of an object turned by ``yaw`` about the vertical."""
    c, s = np.cos(-yaw), np.sin(-yaw)
    return np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]])


def learn_grasp_from_memory(memory: Any, obj_type: str, exclude_policy: str = "tamp",
                            round_object: bool = False) -> dict[str, Any]:
    """A grasp model for an object type from other policies' successful rollouts (PDDLLM-like
    extension: the new type's action parameters come from observed interactions).

    Needs rollouts whose first node records the object's perceived pose (``extra['obj_pos']``, and
    ``extra['obj_quat']`` in rollouts recorded since it was added) and whose actions show the gripper
    closing. At the closing step, the grip site's offset from the object and its finger heading are
    the grasp. With the object's yaw recorded, both are expressed in the object's frame
    (``align_to_object``: a box rotated in another scene is grasped the same way), unless the offsets
    agree better in the world frame, or the caller says the object is round (``round_object``: its
    perceived box, :func:`is_round`) — a round object is held on the robot's side whatever its yaw;
    without the yaw, in the world frame, which holds only for objects placed the way they were. The grasp
    yaw follows TAMP's convention (0 = fingers along world y, i.e. finger-axis heading - pi/2).
    """

    world: list[tuple[NDArray[np.float64], float]] = []
    framed: list[tuple[NDArray[np.float64], float]] = []
    for t in memory.list_trajectories(success=True, is_bridge=False, limit=500):
        if t.policy == exclude_policy or not t.skill.startswith("pick_place"):
            continue
        if category_of((t.context or {}).get("objects", [""])[0]) != obj_type:
            continue
        _, nodes = memory.get_trajectory(t.id)
        first = next((n.extra for n in nodes if n.extra.get("obj_pos")), None)
        if first is None:
            continue
        for prev, cur in zip(nodes, nodes[1:], strict=False):
            a0, a1 = prev.extra.get("action"), cur.extra.get("action")
            if a0 is not None and a1 is not None and a0[6] <= 0 < a1[6]:
                d = np.asarray(cur.robot_state[7:10], float) - np.asarray(first["obj_pos"], float)
                yaw = yaw_of(cur.robot_state[10:14]) - np.pi / 2
                world.append((d, yaw))
                if first.get("obj_quat"):
                    psi = yaw_of(first["obj_quat"])
                    framed.append((_in_frame(d, psi), yaw - psi))
                break
    if not world:
        raise InvalidState(f"no successful rollout of another policy on {obj_type} with recorded object "
                           "positions: nothing to learn the grasp from yet")
    # One frame for all (mixing frames would average apples and pears): the object's, unless the grasps
    # scatter there and agree in the world frame — a round object's perceived yaw is arbitrary, and the hand
    # held the same side of it (the robot's) whatever that yaw was. A box held at its centre agrees in both
    # (its offsets are ~0): the object's frame, where the fingers' heading across its short side holds.
    aligned = (not round_object and len(framed) == len(world)
               and _spread(framed) <= max(2.0 * _spread(world), SPREAD_TOL))
    samples = framed if aligned else world
    off = np.median(np.stack([d for d, _ in samples]), axis=0)
    yaw = _half_turn_mean([y for _, y in samples])
    symmetric = round_object or (not aligned and len(framed) == len(world))
    frame = ("the object's frame" if aligned else "the world frame (no object yaw recorded)" if not symmetric
             else "the world frame (the object is round)" if round_object
             else "the world frame (the grasps agree better there: the object's yaw does not orient them)")
    grasp: dict[str, Any] = {"offset": [round(float(v), 4) for v in off], "yaw": round(yaw, 4),
                             "align_to_object": aligned, "approach_height": 0.08, "lift_height": 0.12}
    if symmetric:  # round as far as the hand is concerned: the same grasp turned about the object is one too
        grasp["turns"] = list(RIM_TURNS)
    return {"description": f"{obj_type}: grasp learned from {len(samples)} successful rollouts of other "
                           f"policies, in {frame}",
            "stackable": False, "support_height": 0.01, "support_radius": 0.03,
            "grasp": grasp,
            "place": {"rest_height": max(0.0, round(float(-off[2]) if off[2] < 0 else 0.01, 4))},
            "learned_from": len(samples)}


def _box(box: Any, instance: str) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(lowest corner, highest corner, extent) of a perceived box; InvalidState when it is degenerate."""

    lo, hi = (np.asarray(c, float) for c in box)
    ext = hi - lo
    if np.any(ext <= 0):
        raise InvalidState(f"the perceived box of {instance} is degenerate: {box}")
    return lo, hi, ext


def _size(ext: NDArray[np.float64]) -> str:
    return f"{ext[0]:.3f} x {ext[1]:.3f} x {ext[2]:.3f} m"


def _rim_grasp(lo: NDArray[np.float64], hi: NDArray[np.float64], ext: NDArray[np.float64]) -> dict[str, Any]:
    """Where a round object wider than the hand is held: its wall on the robot side (-x), fingers
    separating along x across it, just below the top — how TAMP's own bowls are held (objects.yaml). In
    the world frame about the origin: the object is round, its perceived yaw says nothing."""
    centre = 0.5 * (lo + hi)
    return {"offset": [round(float(centre[0] - (0.5 * ext[0] - RIM_INSET)), 4), round(float(centre[1]), 4),
                       round(float(hi[2] - min(RIM_BELOW_TOP, 0.5 * ext[2])), 4)],
            "yaw": round(np.pi / 2, 4), "align_to_object": False, "turns": list(RIM_TURNS),
            "approach_height": 0.08, "lift_height": 0.12}


def _wall_grasp(lo: NDArray[np.float64], hi: NDArray[np.float64], ext: NDArray[np.float64]) -> dict[str, Any]:
    """Where an object wider than the hand both ways, and longer one way than the other, is held: by its
    wall at an end of its narrower side, fingers separating across the wall just below the top, as a rim
    is held. A mug's handle or a pot's spout is what makes such a box long; the narrower side is its body,
    so its ends are body wall. In the object's frame (the long side turns with it), the far end half a turn
    away; whether the object is open there (a mug) or closed (a lidded pot) is for the validation to say."""
    n = int(np.argmin(ext[:2]))
    off = 0.5 * (lo + hi)
    off[n] -= 0.5 * ext[n] - RIM_INSET
    off[2] = hi[2] - min(RIM_BELOW_TOP, 0.5 * ext[2])
    return {"offset": [round(float(v), 4) for v in off],
            "yaw": 0.0 if n == 1 else round(np.pi / 2, 4),  # yaw 0: fingers separate along the object's y
            "align_to_object": True, "turns": [0.0, round(np.pi, 4)],
            "approach_height": 0.08, "lift_height": 0.12}


APPENDAGE_MIN = 0.03  # m beyond a round body: long enough for the finger pads (2 cm) to close on, clear of the body


def _appendage(lo: NDArray[np.float64], hi: NDArray[np.float64], ext: NDArray[np.float64]) -> tuple[int, float, float]:
    """(long axis, the far end's coordinate on it, how far that end reaches beyond a body as wide as the
    narrower side and centred on the origin). The body origin of a pot or a pan is its body's centre, so an
    end that reaches well past the body's half width is an appendage (a handle); a mug's box, centred on its
    origin, reaches only its handle's 1.5-2 cm past the body."""
    n = int(np.argmin(ext[:2]))
    long = 1 - n
    far = float(hi[long]) if abs(float(hi[long])) >= abs(float(lo[long])) else float(lo[long])
    return long, far, abs(far) - 0.5 * float(ext[n])


def _appendage_grasp(lo: NDArray[np.float64], hi: NDArray[np.float64], ext: NDArray[np.float64],
                     appendage: tuple[int, float, float]) -> dict[str, Any]:
    """Where an object wider than the hand both ways is held when one end of its long side reaches past a
    round body (:func:`_appendage`): across the appendage at its middle, fingers separating across the long
    axis, at the grasp depth of its height below the top (a pot's handle stays below its lid's knob). In the
    object's frame; one end only, unless the other reaches as far past the body too."""
    long, far, reach = appendage
    n = 1 - long
    half_body = 0.5 * float(ext[n])
    off = 0.5 * (lo + hi)
    off[long] = np.sign(far) * (half_body + 0.5 * reach)
    off[2] = hi[2] - top_grasp_depth(float(ext[2]))
    other = float(lo[long]) if far == float(hi[long]) else float(hi[long])
    turns = [0.0, round(np.pi, 4)] if abs(other) - half_body >= APPENDAGE_MIN else [0.0]
    return {"offset": [round(float(v), 4) for v in off],
            "yaw": 0.0 if n == 1 else round(np.pi / 2, 4),  # yaw 0: fingers separate along the object's y
            "align_to_object": True, "turns": turns, "approach_height": 0.08, "lift_height": 0.12}


def type_from_shape(obj_type: str, box: Any, instance: str, support: bool = False) -> dict[str, Any]:
    """A TAMP object type from one perceived instance's box (sim/perception.py: lowest and highest
    corner relative to the body origin, in the object's upright frame) — the geometric prior a
    planner uses for an object it has never handled, when no rollout shows how it is held.

    Top-down grasp at the box's xy centre, fingers closing across its thinner horizontal side (which
    must fit the hand), 2.5 cm below the top (4 cm on tall things, half the height of flat ones: policies/top_grasp.py);
    the offset and yaw are in the object's frame (``align_to_object``), so the grasp turns with the
    object. A round object wider than the hand both ways (a bowl, a ramekin) is held by its rim instead
    (:func:`_rim_grasp`), a wide one with an end reaching well past its body (a pot's or a pan's handle) by
    that appendage (:func:`_appendage_grasp`), any other wide one that is longer one way (a mug with its
    short handle) by the wall at an end of its narrower side (:func:`_wall_grasp`). Rest height, height and
    footprint follow from the box. Whether the prior works is for the paired validation to say; grasp
    adaptation can then move its height.

    ``support``: the type is wanted as something to place other objects on (a refused *target*): it
    is stackable, carries at its top within half its narrower side, and when it is wider than the
    hand both ways it gets no grasp (the planner never picks it up) instead of being refused.
    """

    lo, hi, ext = _box(box, instance)
    too_wide = min(ext[0], ext[1]) > HAND_SPAN
    yaw = 0.0 if ext[1] <= ext[0] else np.pi / 2  # yaw 0: fingers close along the object's y
    top = float(hi[2])
    depth = top_grasp_depth(float(ext[2]))
    centre = 0.5 * (lo + hi)
    if not too_wide:
        grasp: dict[str, Any] | None = {
            "offset": [round(float(centre[0]), 4), round(float(centre[1]), 4), round(top - depth, 4)],
            "yaw": round(yaw, 4), "align_to_object": True, "turns": [0.0, round(np.pi, 4)],
            "approach_height": 0.08, "lift_height": 0.12}
        what = "grasp in the object's frame"
    elif support:
        grasp, what = None, "a support only (wider than the hand)"
    elif is_round(box):
        grasp, what = _rim_grasp(lo, hi, ext), "round and wider than the hand: held by its rim"
    elif (appendage := _appendage(lo, hi, ext))[2] >= APPENDAGE_MIN:
        grasp = _appendage_grasp(lo, hi, ext, appendage)
        what = "wider than the hand, one end reaching past its body: held by that appendage"
    else:
        grasp = _wall_grasp(lo, hi, ext)
        what = "wider than the hand and longer one way: held by the wall at an end of its narrower side"
    return {"description": f"{obj_type}: {what}, from the perceived shape of {instance} ({_size(ext)})",
            "stackable": support, "support_height": round(top, 4),
            "support_radius": round(0.5 * float(min(ext[0], ext[1])), 4),
            "footprint_radius": round(0.5 * float(np.hypot(ext[0], ext[1])), 4),
            "height": round(max(top, 0.005), 4),
            "grasp": grasp,
            "place": {"rest_height": round(max(0.0, float(-lo[2])), 4)},
            "learned_from": 0}


SURFACE_EDGE = 0.02  # m kept clear of a perceived top's edges: an origin set there keeps the object on it


def surface_from_shape(obj_type: str, box: Any, origin: Any, quat: Any, instance: str, region: str,
                       at: Any) -> dict[str, Any]:
    """A fixture type whose refused place target is a region *on* it (a cabinet's ``top_side``, a shelf's
    top), from its perceived box and that region's perceived place (the scene's map): a surface there, at
    the region's height, as wide as the box allows around it less :data:`SURFACE_EDGE`; the box is the
    fixture's body, an obstacle the arm carries over. Never picked up. The validation says whether it holds."""

    lo, hi, ext = _box(box, instance)
    off = _in_frame(np.asarray(at, float) - np.asarray(origin, float), yaw_of(np.asarray(quat, float)))
    half = np.minimum(hi[:2] - off[:2], off[:2] - lo[:2]) - SURFACE_EDGE
    if np.any(half <= 0.0) or not lo[2] < off[2] <= hi[2] + SURFACE_EDGE:
        raise InvalidState(f"{instance}_{region} at {np.round(off, 3).tolist()} in its frame is not on the "
                           f"perceived box of {instance} ({_size(ext)}): no surface follows from its shape")
    centre = 0.5 * (lo + hi)
    return {"description": f"{obj_type}: a fixture with a surface at its {region}, from the perceived shape of "
                           f"{instance} ({_size(ext)}) and that region's place",
            "body": {"offset": [round(float(centre[0]), 4), round(float(centre[1]), 4)],
                     "half_size": [round(float(0.5 * ext[0]), 4), round(float(0.5 * ext[1]), 4)],
                     "top": round(float(hi[2]), 4)},
            "regions": {region: {"kind": "surface",
                                 "offset": [round(float(v), 4) for v in off],
                                 "half_size": [round(float(h), 4) for h in half]}},
            "learned_from": 0}


RIM_WALL = 0.015  # taken off each side of a container's perceived box: its walls
RELEASE_ABOVE_RIM = 0.01  # the carried object's origin is set this far above the rim, then released


# A perceived box agrees with a known fixture's body when each side is within this (a cabinet's handles stand
# 5 mm proud of its carcass); on the side its drawers open toward, an open drawer may carry it further out.
BODY_MATCH = 0.012  # m
DRAWER_REACH = 0.25  # m: a drawer's travel (LIBERO's cabinets: 0.16) and its front, with room to spare


def fixture_like(fixtures: Mapping[str, FixtureType], box: Any, instance: str, regions: Iterable[str],
                 joints: Iterable[str]) -> tuple[str, dict[str, Any]] | None:
    """The known fixture type an unknown fixture is a copy of, by what perception and the scene's map show:
    the same named regions (all of the known type's among the instance's), exactly the same joints, and a
    perceived box that is the known type's body on every side (LIBERO's white cabinet is its wooden one in
    another colour) but the one its open drawers stick out of. The known type's model then serves the new
    one, every region, drawer slide and body included. None when no known type matches."""
    lo, hi, _ = _box(box, instance)
    have, moving = set(regions), set(joints)
    for name, known in sorted(fixtures.items()):
        body = known.body
        drawers = [r for r in known.regions.values() if r.joint is not None]
        if body is None or not set(known.regions) <= have or {r.joint for r in drawers} != moving:
            continue
        b_lo = np.asarray(body.offset, float) - np.asarray(body.half_size, float)
        b_hi = np.asarray(body.offset, float) + np.asarray(body.half_size, float)
        fits = abs(float(hi[2]) - body.top) <= BODY_MATCH
        for k in (0, 1):
            # opening lowers the joint (open_below), so the interior moves against its slide vector
            out_lo = any(r.slide is not None and r.slide[k] > 0 for r in drawers)
            out_hi = any(r.slide is not None and r.slide[k] < 0 for r in drawers)
            d_lo, d_hi = float(b_lo[k] - lo[k]), float(hi[k] - b_hi[k])  # how far the box reaches past the body
            fits = fits and (abs(d_lo) <= BODY_MATCH or (out_lo and 0 < d_lo <= DRAWER_REACH)) \
                and (abs(d_hi) <= BODY_MATCH or (out_hi and 0 < d_hi <= DRAWER_REACH))
        if fits:
            spec = known.model_dump(mode="json", exclude_defaults=True)
            spec["description"] = (f"like {name}: {instance}'s perceived box, its regions in the scene's map and "
                                   f"its joints are those of a {name}")
            return name, spec
    return None


def receptacle_from_shape(obj_type: str, box: Any, instance: str, region: str,
                          compartments: Mapping[str, Any] | None = None, origin: Any = None,
                          quat: Any = None) -> dict[str, Any]:
    """A receptacle type for a container object (a tray, a basket) from one perceived instance's box:
    a region named ``region`` (LIBERO's ``contain_region``) over the box's interior, less its walls.
    The planner releases what it carries just above the rim (it has no model of the walls to descend
    between) and lets it drop in; any origin within the interior less a 4 cm object radius will do.
    The container itself is never picked up. Whether this works is for the paired validation to say.

    ``compartments``: where the scene's map puts each of the instance's regions (world positions, by
    region name, ``region`` among them), for a container the map shows more than one region of (a caddy's
    back, front, left and right compartments). Each region is then a compartment centred where the map
    puts it, reaching to the box's walls or halfway to the nearest compartment on each axis, less half a
    wall; all of them are in the type, so the next compartment asked for is known too.
    """

    lo, hi, ext = _box(box, instance)
    half = 0.5 * ext[:2] - RIM_WALL
    if np.any(half <= 0.02):
        raise InvalidState(f"{instance} is {ext[0]:.3f} x {ext[1]:.3f} m across: too small to put things in")
    centre = 0.5 * (lo + hi)
    release = round(float(hi[2]) + RELEASE_ABOVE_RIM, 4)
    size = _size(ext)
    if compartments and len(compartments) > 1:
        if region not in compartments:
            raise InvalidState(f"{instance}_{region} is not among the regions the scene's map shows of {instance}")
        yaw = yaw_of(np.asarray(quat, float))
        at = {name: _in_frame(np.asarray(p, float) - np.asarray(origin, float), yaw)[:2]
              for name, p in compartments.items()}
        regions = {name: _compartment(at, name, lo, hi, instance, release) for name in sorted(at)}
        return {"description": f"{obj_type}: a container of {len(regions)} compartments, from the perceived shape "
                               f"of {instance} ({size}) and where the scene's map puts its regions; things are "
                               "released above its rim",
                "regions": regions, "learned_from": 0}
    inner = np.maximum(half - 0.04, 0.0)
    return {"description": f"{obj_type}: a container, from the perceived shape of {instance} "
                           f"({size}); things are released above its rim",
            "regions": {region: {"kind": "receptacle",
                                 "offset": [round(float(centre[0]), 4), round(float(centre[1]), 4), release],
                                 "half_size": [round(float(half[0]), 4), round(float(half[1]), 4)],
                                 "place_half_size": [round(float(inner[0]), 4), round(float(inner[1]), 4)]}},
            "learned_from": 0}


def _compartment(at: Mapping[str, NDArray[np.float64]], name: str, lo: NDArray[np.float64],
                 hi: NDArray[np.float64], instance: str, release: float) -> dict[str, Any]:
    """One compartment of :func:`receptacle_from_shape`: its centre (the container's frame) and its half
    extents, bounded by the box's walls and by the dividers halfway to its neighbours."""
    me = at[name]
    half = np.minimum(me - (lo[:2] + RIM_WALL), (hi[:2] - RIM_WALL) - me)
    for other, there in at.items():
        if other != name:
            d = np.abs(there - me)
            k = int(np.argmax(d))  # the neighbour lies that way: the divider between them is across that axis
            half[k] = min(half[k], 0.5 * (d[k] - RIM_WALL))
    if np.any(half <= 0.01):
        raise InvalidState(f"{instance}_{name} at {np.round(me, 3).tolist()} in its frame leaves no room inside "
                           f"the perceived box of {instance}")
    return {"kind": "receptacle", "offset": [round(float(me[0]), 4), round(float(me[1]), 4), release],
            "half_size": [round(float(half[0]), 4), round(float(half[1]), 4)],
            "place_half_size": [round(float(v), 4) for v in np.maximum(half - 0.04, 0.0)]}
