"""A PDDL problem from the *perceived* scene: symbols from noisy estimated poses, never ground truth.

Names from perception are typed through the object table (``knowledge.py``): a known movable type
becomes a ``movable`` the planner may grasp; a fixture becomes ``location`` objects for its named
regions; anything else is an unknown object that the planner cannot touch but that still blocks
what it rests on. Geometric relations (on / in / clear / holding / is-open) are decided from the
perceived positions with the per-type radii of the table, so pose noise reaches the plan honestly.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from core.errors import OutOfCompetence
from policies.tamp.knowledge import ObjectTable, Region
from policies.tamp.sharing import Footprint, side_by_side
from sim.subtasks import Subtask
from sim.types import ROBOT_STATE_LAYOUT, ObjectPose

TABLE = "main_table"
TABLE_REGION = "main_table_table"
TABLE_TOP_Z = 0.895  # LIBERO tabletop scenes: the table surface height in world z (m)
_CLOSED_FINGER = 0.03  # finger qpos below this (0.04 = fully open) means the gripper is closing on something
_HOLD_RADIUS = 0.06  # an object origin this close to the grip site while closed is being held
_ON_DZ = (0.005, 0.15)  # a rests on b when a is this much above b (metres)
# A content of a carrier takes up a spot when its origin is this close to it. Spots are 4.6 cm apart: an
# item set at the centre (2.3 cm from each) takes up both, one set at a spot only that one.
SPOT_TAKEN = 0.035
# A named zone of the table from the scene's map (LIBERO's table regions, e.g. the place an object
# started in): a small surface. 6 x 6 cm is the size LIBERO's init regions have; the map gives only
# the centre, so the zone is taken no larger than that.
TABLE_ZONE = Region(kind="surface", offset=(0.0, 0.0, 0.0), half_size=(0.03, 0.03))
# A drawer is shut at its closed end: joint value 0 in the fixture's model (where its region's offset is
# measured), the value LIBERO's Close starts from; a joint read below it is a drawer still out.
SHUT_AT = 0.0


@dataclass(frozen=True)
class RegionRef:
    """A place target: one named region of a perceived fixture, in world coordinates."""

    name: str
    fixture: str
    spec: Region
    centre: np.ndarray  # (3,) world
    yaw: float

    def contains_xy(self, p: np.ndarray, margin: float = 0.0) -> bool:
        d = p[:2] - self.centre[:2]
        c, s = math.cos(-self.yaw), math.sin(-self.yaw)
        local = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
        return bool(np.all(np.abs(local) <= np.asarray(self.spec.half_size) + margin))


@dataclass
class SceneModel:
    """Everything the planner and the executor know about the scene, derived from perception."""

    movables: dict[str, str] = field(default_factory=dict)  # instance -> known type
    regions: dict[str, RegionRef] = field(default_factory=dict)
    unknown: list[str] = field(default_factory=list)
    poses: dict[str, np.ndarray] = field(default_factory=dict)  # perceived positions
    facts: list[tuple[str, ...]] = field(default_factory=list)
    spots: dict[str, tuple[str, np.ndarray]] = field(default_factory=dict)  # carrier spot -> (carrier, world xy)
    yaws: dict[str, float] = field(default_factory=dict)  # perceived yaw of each carrier with spots
    # a surface region with a goal box and what stands on it (policies/tamp/sharing.py)
    standing: dict[str, list[str]] = field(default_factory=dict)


def pushable(ref: RegionRef) -> bool:
    """A drawer whose front can be found from the fixture's model: a slide on a joint and a handle height."""
    spec = ref.spec
    return spec.slide is not None and spec.joint is not None and spec.front_height is not None \
        and spec.open_below is not None


def yaw_of(quat_xyzw: np.ndarray) -> float:
    x, y, z, w = (float(v) for v in quat_xyzw)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _regions(perception: Mapping[str, ObjectPose], articulation: dict[str, float],
             table: ObjectTable) -> dict[str, RegionRef]:
    out: dict[str, RegionRef] = {}
    fixtures: dict[str, tuple[np.ndarray, float]] = {
        name: (np.asarray(p.position, float), yaw_of(np.asarray(p.quaternion, float)))
        for name, p in perception.items() if table.fixture_type(name)}
    # The table is where everything starts; a perception system knows its own workspace.
    fixtures.setdefault(TABLE, (np.array([0.0, 0.0, TABLE_TOP_Z]), 0.0))
    for name, (pos, yaw) in fixtures.items():
        ftype = table.fixture_type(name)
        assert ftype is not None
        for rname, spec in table.fixtures[ftype].regions.items():
            off = np.asarray(spec.offset, float)
            if spec.slide is not None and spec.joint is not None:  # a drawer interior moves with the drawer
                off = off + np.asarray(spec.slide, float) * articulation.get(f"{name}_{spec.joint}", 0.0)
            c, s = math.cos(yaw), math.sin(yaw)
            centre = pos + np.array([c * off[0] - s * off[1], s * off[0] + c * off[1], off[2]])
            out[f"{name}_{rname}"] = RegionRef(f"{name}_{rname}", name, spec, centre, yaw)
    return out


def _holding(robot_state: np.ndarray | None, poses: dict[str, np.ndarray]) -> str | None:
    if robot_state is None:
        return None
    g0, g1 = ROBOT_STATE_LAYOUT["gripper"]
    e0, e1 = ROBOT_STATE_LAYOUT["eef_pos"]
    fingers = np.abs(np.asarray(robot_state[g0:g1], float))
    if float(fingers.max()) >= _CLOSED_FINGER or float(fingers.min()) < 0.002:
        return None  # open, or closed on nothing (fully shut)
    eef = np.asarray(robot_state[e0:e1], float)
    best = min(poses, key=lambda n: float(np.linalg.norm(poses[n] - eef)), default=None)
    if best is not None and float(np.linalg.norm(poses[best] - eef)) < _HOLD_RADIUS:
        return best
    return None


def table_zones(scene_map: Mapping[str, Any] | None, perception: Mapping[str, ObjectPose]) -> dict[str, np.ndarray]:
    """The zones of a scene map that belong to the table, not to a perceived object or fixture
    (whose regions move with them and are derived from their perceived poses instead)."""
    if not scene_map:
        return {}
    owners = tuple(f"{name}_" for name in perception)
    return {n: np.asarray(p, float) for n, p in scene_map.items() if not n.startswith(owners)}


def build_scene(perception: Mapping[str, ObjectPose], articulation: dict[str, float],
                robot_state: np.ndarray | None, table: ObjectTable,
                zones: Mapping[str, np.ndarray] | None = None) -> SceneModel:
    """Type the perceived names and derive the symbolic state from their estimated poses.
    ``zones``: named table zones (centres) from the scene's map, place targets like any surface."""
    scene = SceneModel()
    scene.regions = _regions(perception, articulation, table)
    for name, centre in (zones or {}).items():
        at = np.array([float(centre[0]), float(centre[1]), TABLE_TOP_Z])
        scene.regions.setdefault(name, RegionRef(name, TABLE, TABLE_ZONE, at, 0.0))
    for name, pose in perception.items():
        if table.fixture_type(name):
            continue
        scene.poses[name] = np.asarray(pose.position, float)
        otype = table.object_type(name)
        if otype is None:
            scene.unknown.append(name)
        else:
            scene.movables[name] = otype
    facts: list[tuple[str, ...]] = []
    held = _holding(robot_state, {n: scene.poses[n] for n in scene.movables})
    facts.append(("holding", held) if held else ("handempty",))
    covered: set[str] = set()
    contents: dict[str, list[str]] = {}
    for name, p in scene.poses.items():
        if name == held:
            continue
        support = _support_of(name, p, scene, table)
        if support is None:
            continue
        kind, target = support
        covered.add(target)
        if kind == "on" and target in scene.regions:
            scene.standing.setdefault(target, []).append(name)
        if target in scene.movables and table.objects[scene.movables[target]].load_spots:
            contents.setdefault(target, []).append(name)
            kind = "in-carrier"
        if name in scene.movables:
            facts.append((kind, name, target))
    for carrier, otype in scene.movables.items():
        if table.objects[otype].load_spots and carrier != held:
            facts += _spot_facts(scene, carrier, perception[carrier], table.objects[otype].load_spots,
                                 contents.get(carrier, []))
    for name, otype in scene.movables.items():
        if table.objects[otype].grasp is not None:
            facts.append(("graspable", name))
        if table.objects[otype].stackable:
            facts.append(("stackable", name))
        if table.objects[otype].layable:
            facts.append(("elongated", name))
        if table.objects[otype].carrier:
            facts.append(("carrier", name))
        if name not in covered:
            facts.append(("clear", name))
    for rname, ref in scene.regions.items():
        spec = ref.spec
        if spec.kind in ("surface", "cradle"):
            facts.append((spec.kind, rname))
            free = rname not in covered or _room_beside(ref, scene, perception, table)
            facts.append(("roomy", rname) if spec.roomy else ("clear", rname) if free else ())
        else:
            facts.append(("receptacle", rname))
            if spec.joint is None:
                facts.append(("is-open", rname))
            else:
                value = articulation.get(f"{ref.fixture}_{spec.joint}")
                # Unknown articulation state counts as closed: the planner must not assume access.
                if value is not None and spec.open_below is not None and value < spec.open_below:
                    facts.append(("is-open", rname))
                if pushable(ref):
                    facts.append(("pushable", rname))
                    if value is not None and value >= SHUT_AT:
                        facts.append(("shut", rname))
    scene.facts = [f for f in facts if f]
    return scene


def lifted(scene: SceneModel, goal: list[tuple[str, ...]]) -> SceneModel | None:
    """The scene as if the goal's object, which the model says already rests on / in the goal's target,
    were still on the table: what to plan from when the simulator says the goal does not hold though the
    model says it does (a bowl on the plate but off its centre, which LIBERO's On does not count). The
    plan then picks it from where it is and sets it down again, centred. None when the model has nothing
    to lift: the goal is not a single placement that holds, or the hand is not empty."""
    first = goal[0] if goal else ()
    if len(first) != 3 or first[0] not in ("on", "in") or first not in scene.facts \
            or ("handempty",) not in scene.facts or TABLE_REGION not in scene.regions:
        return None
    _, obj, target = first
    covered = any(f[0] in ("on", "in") and f[2] == target and f[1] != obj for f in scene.facts)
    ref = scene.regions.get(target)
    frees = not covered and (target in scene.movables or (ref is not None and ref.spec.kind != "receptacle"
                                                          and not ref.spec.roomy))
    facts = [f for f in scene.facts if f != first] + [("on", obj, TABLE_REGION)]
    if frees and ("clear", target) not in facts:
        facts.append(("clear", target))
    return dataclasses.replace(scene, facts=facts)


def footprint_of(pose: ObjectPose, radius: float) -> Footprint:
    """An object's footprint for sharing a surface: its perceived yaw and box, or a disc of ``radius``."""
    return (yaw_of(np.asarray(pose.quaternion, float)), pose.box, radius)


def sharer(scene: SceneModel, region: str, obj: str | None = None) -> str | None:
    """The one thing the planner can move that stands on a surface region with a goal box (other than
    ``obj``): what a second thing set there must share the box with (policies/tamp/sharing.py)."""
    ref = scene.regions.get(region)
    there = [n for n in scene.standing.get(region, []) if n != obj]
    if ref is None or ref.spec.place_half_size is None or len(there) != 1 or there[0] not in scene.movables:
        return None
    return there[0]


def _room_beside(ref: RegionRef, scene: SceneModel, perception: Mapping[str, ObjectPose], table: ObjectTable) -> bool:
    """A surface with a goal box where one thing the planner can move stands: room for one more like it
    beside it (each at one end of the box if need be, policies/tamp/sharing.py)."""
    other = sharer(scene, ref.name)
    if other is None or ref.spec.place_half_size is None:
        return False
    pose = perception[other]
    own = footprint_of(pose, table.objects[scene.movables[other]].footprint_radius)
    return side_by_side(ref.centre, ref.yaw, ref.spec.place_half_size, pose.position, own, own) is not None


def _spot_facts(scene: SceneModel, carrier: str, pose: ObjectPose, spots: tuple[tuple[float, float], ...],
                contents: list[str]) -> list[tuple[str, ...]]:
    """A carrier's spots (in the world, from its perceived pose) and which content takes up which.
    A content outside the set takes up spots as well: the planner cannot move it, so they stay taken."""
    yaw = yaw_of(np.asarray(pose.quaternion, float))
    scene.yaws[carrier] = yaw
    c, s_ = math.cos(yaw), math.sin(yaw)
    origin = np.asarray(pose.position, float)[:2]
    facts: list[tuple[str, ...]] = []
    taken: dict[str, list[str]] = {n: [] for n in contents}
    for k, (u, v) in enumerate(spots):
        name = f"{carrier}__spot{k}"
        xy = origin + np.array([c * u - s_ * v, s_ * u + c * v])
        scene.spots[name] = (carrier, xy)
        facts.append(("spot-of", name, carrier))
        by = [n for n in contents if float(np.linalg.norm(scene.poses[n][:2] - xy)) < SPOT_TAKEN]
        for n in by:
            taken[n].append(name)
        if not by:
            facts.append(("free", name))
    for n, where in taken.items():
        if n not in scene.movables:
            continue
        facts += [("uses", n, w) for w in where]
        facts.append(("spotless", n) if not where else ("single", n) if len(where) == 1 else ("double", n))
    return facts


def _support_of(name: str, p: np.ndarray, scene: SceneModel,
                table: ObjectTable) -> tuple[str, str] | None:
    """What ``name`` rests on (('on', x) or ('in', region)), judged from perceived positions. An object
    outside the set does not count as a support: the problem has no symbol for it (it is an obstacle),
    so what rests on it is said to rest on what holds it up as far as the planner knows, the table."""
    best: tuple[float, str] | None = None
    for other, q in scene.poses.items():
        otype = scene.movables.get(other)
        if other == name or otype is None:
            continue
        radius = table.objects[otype].support_radius
        dxy = float(np.linalg.norm(p[:2] - q[:2]))
        dz = float(p[2] - q[2])
        # what it rests on is the nearest support below it: the pudding bc_pickplace left lying on the
        # butter in the pan rests on the butter, though it is nearer the pan's centre
        if dxy < radius and _ON_DZ[0] < dz < _ON_DZ[1] and (best is None or dz < best[0]):
            best = (dz, other)
    if best is not None:
        return ("on", best[1])
    for rname, ref in scene.regions.items():
        if ref.spec.roomy:
            continue
        if ref.spec.kind == "receptacle":
            if ref.contains_xy(p) and abs(float(p[2] - ref.centre[2])) < 0.06:
                return ("in", rname)
        elif ref.contains_xy(p) and -0.03 < float(p[2] - ref.centre[2]) < 0.12:
            return ("on", rname)
    return ("on", TABLE_REGION)


def goal_for(subtask: Subtask, scene: SceneModel) -> list[tuple[str, ...]]:
    """The subtask as PDDL goal facts, or OutOfCompetence when the domain cannot even express it."""
    obj, target = subtask.obj, subtask.target
    if subtask.skill in ("pick_place_on", "pick_place_in"):
        assert target is not None
        if subtask.skill == "pick_place_in" and target not in scene.regions and \
                any(target.startswith(f"{u}_") for u in scene.unknown):
            raise _unknown_target(subtask, scene)  # a container outside the set: what can go in depends on it first
        if obj in scene.unknown:
            raise OutOfCompetence(
                f"TAMP has no grasp model for {obj!r}: its type is not in the known object set "
                f"({', '.join(sorted(set(scene.movables.values())) or ['none'])} perceived here)",
                details={"reason": "unknown_object", "object": obj})
        if obj not in scene.movables:
            raise OutOfCompetence(f"{obj!r} is not perceived in the scene as a movable object",
                                  details={"reason": "not_perceived", "object": obj})
        if ("graspable", obj) not in scene.facts:
            raise OutOfCompetence(
                f"TAMP knows {obj!r} ({scene.movables[obj]}) only as a support to place things on: its type has "
                "no grasp (it is wider than the hand)", details={"reason": "support_only", "object": obj})
        if subtask.skill == "pick_place_on":
            if any(carrier == target for carrier, _ in scene.spots.values()):
                # into a carrier with spots; what lies in it now must still lie in it after (the planner
                # may move it to another spot to make room, never out)
                return [("in-carrier", obj, target)] + [f for f in scene.facts
                                                        if f[0] == "in-carrier" and f[2] == target and f[1] != obj]
            if target in scene.movables or (target in scene.regions
                                            and scene.regions[target].spec.kind in ("surface", "cradle")):
                # what stands on a shared surface stays on it (it may be moved to one end to make room)
                shared = target in scene.regions and scene.regions[target].spec.place_half_size is not None
                stays: list[tuple[str, ...]] = [("on", n, target) for n in scene.standing.get(target, [])
                                                if shared and n != obj and n in scene.movables]
                return [("on", obj, target), *stays]
        elif target in scene.regions and scene.regions[target].spec.kind == "receptacle":
            return [("in", obj, target)]
        raise _unknown_target(subtask, scene)
    if subtask.skill == "open" and obj in scene.regions and scene.regions[obj].spec.kind == "receptacle":
        return [("is-open", obj)]  # expressible, but no action achieves it: the planner will say so
    if subtask.skill == "close" and obj in scene.regions and pushable(scene.regions[obj]):
        return [("shut", obj)]
    if subtask.skill == "close" and obj not in scene.regions and any(obj.startswith(f"{u}_") for u in scene.unknown):
        # a drawer of a perceived fixture outside the set: what it is (and whether its front can be pushed)
        # depends on the fixture's model first
        raise OutOfCompetence(
            f"drawer {obj!r} is not a known receptacle of the TAMP object set: its fixture is outside the set",
            details={"reason": "unknown_target", "target": obj})
    raise OutOfCompetence(
        f"the TAMP domain cannot express {subtask.skill!r} on {obj!r}: besides pick-and-place it only pushes "
        "shut a drawer it models; it has no action that opens anything, turns a knob or closes a door",
        details={"reason": "inexpressible_goal", "skill": subtask.skill})


def _unknown_target(subtask: Subtask, scene: SceneModel) -> OutOfCompetence:
    kind = "surface" if subtask.skill == "pick_place_on" else "receptacle"
    known = ", ".join(sorted(list(scene.movables) + list(scene.regions)))
    return OutOfCompetence(
        f"target {subtask.target!r} is not a known {kind} of the TAMP object set (known here: {known})",
        details={"reason": "unknown_target", "target": subtask.target},
    )


def _sym(name: str) -> str:
    return name.lower()


def problem_pddl(scene: SceneModel, goal: list[tuple[str, ...]], name: str = "perceived-scene") -> str:
    """The PDDL problem text for pyperplan."""
    objs = [f"{_sym(n)} - movable" for n in sorted(scene.movables)]
    objs += [f"{_sym(n)} - location" for n in sorted(scene.regions)]
    objs += [f"{_sym(n)} - spot" for n in sorted(scene.spots)]
    init = "\n    ".join("(" + " ".join(_sym(t) for t in f) + ")" for f in scene.facts)
    goals = " ".join("(" + " ".join(_sym(t) for t in g) + ")" for g in goal)
    return (f"(define (problem {name})\n  (:domain roboharness-tabletop)\n"
            f"  (:objects\n    {' '.join(objs)})\n  (:init\n    {init})\n  (:goal (and {goals})))\n")
