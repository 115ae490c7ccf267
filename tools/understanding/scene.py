"""Scene description from perception only, and resolution of referring expressions over it.

Inputs are what a perception system gives: estimated object poses (``Observation.perception``),
articulation estimates (``Observation.articulation``: drawer slides, hinges, knobs) and, where the
simulator names them, region names. Nothing here reads ground truth or the task's goal.

Spatial words follow LIBERO's convention, the view of its agentview camera, which faces the robot from
across the table (and the roboharness_lh task files): "left" is −y, "right" +y, "front" is toward the
camera (+x: LIBERO's stove_front_region lies +x of the stove), "behind" toward the robot (−x). Within a
category (all bowls, all plates) each object gets a lateral and a depth label; "middle" is the
object between the extremes along the axis of largest spread, "side" objects are at its ends.
This is what "the middle bowl", "the side bowl", "the remaining bowls" and "the already-open
drawer" need.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from core.errors import InvalidInput
from sim.perception import heading
from sim.types import ObjectPose

Lateral = Literal["left", "middle", "right"]
Depth = Literal["behind", "middle", "front"]
Level = Literal["top", "middle", "bottom"]
PartKind = Literal["drawer", "door", "knob", "joint"]
# by the fixture's own model where the simulator gives one; "unknown" for a joint no rule labels
PartState = Literal["open", "partly_open", "closed", "on", "partly_on", "off", "unknown"]
Leaning = Literal["open", "partly_open", "closed"]
Relation = Literal["on", "in", "left_of", "in_front_of"]
_LATERAL: tuple[Lateral, Lateral, Lateral] = ("left", "middle", "right")  # low y, between, high y
_DEPTH: tuple[Depth, Depth, Depth] = ("behind", "middle", "front")  # low x, between, high x
_Label = TypeVar("_Label", bound=str)

_CONTAINERS = ("basket", "bowl", "caddy", "box", "tray", "drawer", "pot", "mug")
_RADIUS = {"plate": 0.09, "tray": 0.14, "basket": 0.11, "bowl": 0.07, "caddy": 0.12, "stove": 0.12,
           "box": 0.08, "pot": 0.08}


def category_of(name: str) -> str:
    """'akita_black_bowl_1' -> 'akita_black_bowl' (an instance name minus its index)."""
    head, _, tail = name.rpartition("_")
    return head if tail.isdigit() and head else name


def noun_of(category: str) -> str:
    """'akita_black_bowl' -> 'bowl': the head noun referring expressions use."""
    return category.rsplit("_", 1)[-1]


@dataclass
class SceneObject:
    name: str
    category: str
    noun: str
    position: NDArray[np.float64]
    quaternion: NDArray[np.float64]
    lateral: Lateral | None = None  # within its category (None if alone)
    depth: Depth | None = None  # within its category
    on: str | None = None
    inside: str | None = None
    # (2, 3) perceived extent about the origin, upright frame (sim.types.ObjectPose)
    box: NDArray[np.float64] | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "category": self.category, "noun": self.noun,
               "position": [round(float(v), 4) for v in self.position],
               "quaternion": [round(float(v), 4) for v in self.quaternion],
               "lateral": self.lateral, "depth": self.depth, "on": self.on, "inside": self.inside}
        if self.box is not None:
            out["box"] = [[round(float(v), 4) for v in corner] for corner in self.box]
        return out


@dataclass
class Articulated:
    joint: str
    owner: str
    kind: PartKind
    level: Level | None
    value: float
    state: PartState
    region: str | None = None
    # a drawer's coarse state for referring expressions (open past open_threshold of travel, closed
    # within 1 cm): "the open drawer" is the one pulled out, even where perception noise or a push
    # leaves it short of what its model calls open
    leaning: Leaning | None = None
    # a drawer's sweep: the table-plane rectangle (4 xy corners) its box covers when pulled all the way
    # out, from the fixture's perceived box and the slide's axis and range; what stands there is in its way
    sweep: list[list[float]] | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"joint": self.joint, "owner": self.owner, "kind": self.kind, "level": self.level,
                "value": round(self.value, 4), "state": self.state, "region": self.region,
                **({"leaning": self.leaning} if self.leaning else {}),
                **({"sweep": self.sweep} if self.sweep else {})}


@dataclass
class SceneDescription:
    objects: dict[str, SceneObject]
    articulated: list[Articulated]
    regions: list[dict[str, Any]]
    relations: list[tuple[str, Relation, str]] = field(default_factory=list)  # (subject, relation, object)

    def by_noun(self, noun: str) -> list[SceneObject]:
        noun = noun.lower().rstrip("s") if noun.lower() not in self._nouns() else noun.lower()
        return [o for o in self.objects.values() if o.noun == noun or o.category == noun]

    def _nouns(self) -> set[str]:
        return {o.noun for o in self.objects.values()}


# A fixture model's pair of ranges -> the label at each end and the one between them.
_MODEL_LABELS: dict[tuple[str, str], tuple[PartState, PartState, PartState]] = {
    ("open", "close"): ("open", "closed", "partly_open"), ("turnon", "turnoff"): ("on", "off", "partly_on")}


def model_state(value: float, model: Mapping[str, Sequence[float]]) -> PartState | None:
    """The state a fixture's own model gives a joint value (LIBERO's open/close or turn-on/turn-off
    ranges: a drawer is open past 14 cm of travel, a microwave door past 1.3 rad, a knob on from
    0.5), inclusive at the range edges; the label between the two ranges says neither holds. None
    when the model has neither pair."""
    for (hi_key, lo_key), (at_hi, at_lo, between) in _MODEL_LABELS.items():
        if hi_key in model and lo_key in model:
            far, rest = model[hi_key], model[lo_key]
            if float(np.mean(far)) < float(np.mean(rest)):  # the joint opens toward negative values
                return at_hi if value <= max(far) else at_lo if value >= min(rest) else between
            return at_hi if value >= min(far) else at_lo if value <= max(rest) else between
    return None


def _articulated(joint: str, value: float, open_threshold: float,
                 model: Mapping[str, Sequence[float]] | None = None) -> Articulated:
    """One part, labelled by its fixture's model where the simulator gives one, else by a heuristic
    (a drawer open past ``open_threshold`` of travel, a door past 0.3 rad, a knob on from 0.5)."""
    j = joint.lower()
    known = model_state(value, model) if model else None
    levels: tuple[Level, ...] = ("top", "middle", "bottom")
    for level in levels:
        if j.endswith(f"_{level}_level"):
            owner = joint[: -len(f"_{level}_level")]
            travel = abs(value)
            leaning: Leaning = "open" if travel >= open_threshold else ("closed" if travel < 0.01 else "partly_open")
            return Articulated(joint, owner, "drawer", level, value, known or leaning, f"{owner}_{level}_region",
                               leaning=leaning)
    if "button" in j or "knob" in j:
        owner = joint.rsplit("_", 1)[0]
        return Articulated(joint, owner, "knob", None, value, known or ("on" if value >= 0.5 else "off"))
    if "door" in j or "hinge" in j or known in ("open", "closed", "partly_open"):
        owner = joint.rsplit("_", 1)[0]
        return Articulated(joint, owner, "door", None, value, known or ("open" if abs(value) >= 0.3 else "closed"))
    return Articulated(joint, joint.rsplit("_", 1)[0], "joint", None, value, known or "unknown")


def drawer_sweep(part: Articulated, owner: SceneObject, geometry: Mapping[str, Any],
                 model: Mapping[str, Sequence[float]]) -> list[list[float]] | None:
    """Where a drawer is when fully open: the rectangle from its fixture's front (the side it opens
    toward, less what it is open now) out by its whole travel, as wide as the fixture.

    The slide's world axis and range (``geometry``) and its closed range (``model``) give the direction
    and the travel; the fixture's perceived box (its upright frame, turned by its heading) the front and
    the width. None without a slide, a box or a closed range, or for a slide that barely moves in the
    table plane."""
    if geometry.get("kind") != "slide" or owner.box is None or "close" not in model:
        return None
    axis = np.asarray(geometry["axis"], float)
    lo, hi = (float(v) for v in geometry["limits"])
    closed = [float(v) for v in model["close"]]
    far = lo if abs(lo - np.mean(closed)) > abs(hi - np.mean(closed)) else hi  # the end of the range away from closed
    shut = min(closed, key=lambda v: abs(v - far))  # the closed range's edge toward open: out 0 m there
    out = axis[:2] * (far - shut)
    travel = float(np.linalg.norm(out))
    if travel < 0.01:
        return None
    d = out / travel
    side = np.array([-d[1], d[0]])
    yaw = heading(Rotation.from_quat(owner.quaternion).as_matrix())
    rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    corners = np.array([owner.position[:2] + rot @ np.array([x, y])
                        for x in (owner.box[0][0], owner.box[1][0]) for y in (owner.box[0][1], owner.box[1][1])])
    now = max(0.0, float(np.dot(axis[:2] * (part.value - shut), d)))  # how far it is out already
    front = float((corners @ d).max()) - now
    across = corners @ side
    return [[round(float(v), 4) for v in a * d + b * side]
            for a, b in ((front, across.min()), (front + travel, across.min()),
                         (front + travel, across.max()), (front, across.max()))]


def _label(values: NDArray[np.float64], tol: float, names: tuple[_Label, _Label, _Label]) -> list[_Label | None]:
    """Ordinal labels along one axis: low / middle / high, or None where the spread is within tol."""
    n = len(values)
    if n < 2 or float(values.max() - values.min()) <= tol:
        return [None] * n
    order = np.argsort(values, kind="stable")
    out: list[_Label | None] = [names[1]] * n
    lo, hi = values[order[0]], values[order[-1]]
    for i in range(n):
        if values[i] - lo <= tol and (n == 2 or values[i] < hi - tol):
            out[i] = names[0]
        elif hi - values[i] <= tol:
            out[i] = names[2]
    return out


# Named places an object can rest on or in, by region-name suffix: (kind, xy radius, z range above/below the site).
_SURFACES = (("_top_side", 0.11, (-0.01, 0.12)), ("_cook_region", 0.09, (-0.03, 0.12)))
_INTERIORS = (("_heating_region", 0.12, (-0.08, 0.10)), ("_contain_region", 0.10, (-0.05, 0.10)))


def _region_relations(objects: dict[str, SceneObject], fixtures: set[str], places: Mapping[str, Any],
                      relations: list[tuple[str, Relation, str]]) -> None:
    """Support by named regions (a fixture's top, a burner, a drawer, a tray) from region positions:
    a bowl on top of the cabinet is 'on wooden_cabinet_1_top_side', a bowl in the open drawer
    'inside wooden_cabinet_1_top_region'. Object-on-object relations found before are kept."""
    for o in objects.values():
        if o.name in fixtures:
            continue
        for name, where in places.items():
            p = np.asarray(where, float)
            dxy = float(np.linalg.norm(o.position[:2] - p[:2]))
            dz = float(o.position[2] - p[2])
            drawer = any(name.endswith(f"_{lvl}_region") for lvl in ("top", "middle", "bottom")) and "cabinet" in name
            if o.inside is None and (drawer and dxy < 0.09 and -0.06 < dz < 0.06
                                     or any(name.endswith(sfx) and dxy < r and lo < dz < hi
                                            for sfx, r, (lo, hi) in _INTERIORS)):
                o.inside = name
                relations.append((o.name, "in", name))
            elif o.on is None and o.inside is None and any(name.endswith(sfx) and dxy < r and lo < dz < hi
                                                           for sfx, r, (lo, hi) in _SURFACES):
                o.on = name
                relations.append((o.name, "on", name))


def describe_scene(perception: Mapping[str, ObjectPose], articulation: Mapping[str, float] | None = None,
                   region_names: Iterable[str] = (), *, middle_tolerance: float = 0.03,
                   open_threshold: float = 0.1,
                   region_positions: Mapping[str, Any] | None = None,
                   articulation_model: Mapping[str, Mapping[str, Sequence[float]]] | None = None,
                   articulation_geometry: Mapping[str, Mapping[str, Any]] | None = None) -> SceneDescription:
    """Objects with poses, per-category ordinal labels, on/in support relations, articulated parts (a
    drawer with its sweep where its fixture's model and box give one)."""
    if not perception:
        raise InvalidInput("perception reported no objects: nothing to describe", field="session_id")
    model = articulation_model or {}
    arts = [_articulated(j, float(v), open_threshold, model.get(j)) for j, v in sorted((articulation or {}).items())]
    fixtures = {a.owner for a in arts}
    objects = {n: SceneObject(n, category_of(n), noun_of(category_of(n)), np.asarray(p.position, float),
                              np.asarray(p.quaternion, float),
                              box=None if p.box is None else np.asarray(p.box, float))
               for n, p in sorted(perception.items())}
    for part in arts:
        geo = (articulation_geometry or {}).get(part.joint)
        if part.kind == "drawer" and geo and part.owner in objects and part.joint in model:
            part.sweep = drawer_sweep(part, objects[part.owner], geo, model[part.joint])
    # Ordinal labels within each category (fixtures such as cabinets and stoves are skipped).
    groups: dict[str, list[SceneObject]] = {}
    for o in objects.values():
        if o.name not in fixtures:
            groups.setdefault(o.noun, []).append(o)
    for members in groups.values():
        pos = np.array([m.position for m in members])
        for m, lat in zip(members, _label(pos[:, 1], middle_tolerance, _LATERAL), strict=True):
            m.lateral = lat
        for m, dep in zip(members, _label(pos[:, 0], middle_tolerance, _DEPTH), strict=True):
            m.depth = dep
    relations: list[tuple[str, Relation, str]] = []
    for a in objects.values():
        best: tuple[float, SceneObject] | None = None
        for b in objects.values():
            if a is b or b.name in fixtures:
                continue
            dz = a.position[2] - b.position[2]
            dxy = float(np.linalg.norm(a.position[:2] - b.position[:2]))
            if 0.0 < dz < 0.12 and dxy < _RADIUS.get(b.noun, 0.07) and (best is None or dxy < best[0]):
                best = (dxy, b)
        if best is not None:
            b = best[1]
            if b.noun in _CONTAINERS:
                a.inside = b.name
                relations.append((a.name, "in", b.name))
            else:
                a.on = b.name
                relations.append((a.name, "on", b.name))
    for members in groups.values():
        for a in members:
            for b in members:
                if a is b:
                    continue
                if b.position[1] - a.position[1] > middle_tolerance:
                    relations.append((a.name, "left_of", b.name))
                if a.position[0] - b.position[0] > middle_tolerance:
                    relations.append((a.name, "in_front_of", b.name))
    if region_positions:
        _region_relations(objects, fixtures, region_positions, relations)
    regions: list[dict[str, Any]] = []
    art_regions = {a.region: a for a in arts if a.region}
    for r in sorted(set(region_names) | set(art_regions)):
        art = art_regions.get(r)
        owner = art.owner if art else next((f for f in fixtures | set(objects) if r.startswith(f + "_")), "")
        where: list[float] | None
        if region_positions and r in region_positions:
            where = [round(float(v), 4) for v in region_positions[r]]
        else:
            where = [round(float(v), 4) for v in objects[owner].position] if owner in objects else None
        regions.append({"name": r, "owner": owner, "kind": art.kind if art else None,
                        "level": art.level if art else None, "state": art.state if art else None,
                        **({"leaning": art.leaning} if art and art.leaning else {}),
                        **({"sweep": art.sweep} if art and art.sweep else {}), "position": where})
    return SceneDescription(objects, arts, regions, relations)


@dataclass(frozen=True)
class Resolution:
    expression: str
    names: list[str]
    rule: str
    ambiguous: bool


def resolve(scene: SceneDescription, expression: str, exclude: Iterable[str] = ()) -> Resolution:
    """Resolve a referring expression over the scene: 'the middle bowl', 'the left plate',
    'the remaining bowls', 'the side bowl', 'the already-open drawer', 'the bowl on the plate'.

    ``exclude`` names objects already handled (what "remaining" and "other" leave out)."""
    words = expression.lower().replace("-", " ").split()
    excluded = set(exclude)
    if "drawer" in words or "drawers" in words:
        drawers = [a for a in scene.articulated if a.kind == "drawer"]
        for state in ("open", "closed"):
            if state in words:
                drawers = [a for a in drawers if (a.leaning or a.state) == state]
        for level in ("top", "middle", "bottom"):
            if level in words:
                drawers = [a for a in drawers if a.level == level]
        names = [a.region or a.joint for a in drawers]
        return Resolution(expression, names, "drawer by state/level", len(names) != 1)
    nouns = [w for w in words if scene.by_noun(w)]
    if not nouns:
        raise InvalidInput(f"no object in the scene matches {expression!r}; objects: {sorted(scene.objects)}",
                           field="expression")
    head = nouns[0]
    cands = [o for o in scene.by_noun(head) if o.name not in excluded]
    plural = any(w.endswith("s") and scene.by_noun(w) and w.rstrip("s") == head.rstrip("s") for w in words)
    if "remaining" in words or "other" in words or "rest" in words:
        return Resolution(expression, [o.name for o in cands], "category minus handled objects",
                          not plural and len(cands) != 1)
    if len(nouns) > 1 and ("on" in words or "in" in words):  # "the bowl on the plate"
        supports = {o.name for o in scene.by_noun(nouns[1])}
        cands = [o for o in cands if o.on in supports or o.inside in supports]
        return Resolution(expression, [o.name for o in cands], "support relation", len(cands) != 1)
    rule = "category"
    for word, attr in (("left", "lateral"), ("right", "lateral"), ("front", "depth"), ("behind", "depth"),
                       ("back", "depth")):
        if word in words:
            want = "behind" if word == "back" else word
            cands = [o for o in cands if getattr(o, attr) == want]
            rule = f"{attr} = {want}"
    if "middle" in words or "center" in words or "centre" in words:
        spread = _spread_axis(scene.by_noun(head))
        cands = [o for o in cands if getattr(o, spread) == "middle"]
        rule = f"{spread} = middle"
    elif "side" in words:
        spread = _spread_axis(scene.by_noun(head))
        cands = [o for o in cands if getattr(o, spread) not in ("middle", None)]
        rule = f"{spread} at an end (side)"
    names = [o.name for o in cands]
    return Resolution(expression, names, rule, not plural and len(names) != 1)


def _spread_axis(members: list[SceneObject]) -> str:
    if len(members) < 2:
        return "lateral"
    pos = np.array([m.position for m in members])
    return "lateral" if np.ptp(pos[:, 1]) >= np.ptp(pos[:, 0]) else "depth"
