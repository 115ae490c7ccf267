"""Ground parsed steps in the perceived scene: noun phrases → object and region names → Subtasks.

The scene is what the scene-description tool returns (perception only): objects with estimated
positions and relations, and the named regions and parts of fixtures with their state. The agent
never sees the task's BDDL goal.

Spatial words follow LIBERO's convention, the view of its agentview camera, which faces the robot
from across the table (and the roboharness_lh task files): "left" is −y, "right" +y, "front" is toward
the camera (+x: LIBERO's stove_front_region lies +x of the stove), "back" or "behind" toward the robot
(−x); "near" and "far" are said of the robot (near: −x). A placement beside something ("to the right of
the plate") goes to a free zone of the table's map on that side of it.

Without the scene-description tool (the "no understanding" ablation) the agent has only the object names
start_session returns: ``agent.blind.blind_scene`` builds a Scene of names, with the fixtures' parts guessed from
LIBERO's naming convention and no positions, relations or states. A referring expression the instruction
alone does not settle ("the middle bowl" among three) is then a guess, uniform over the candidates and
seeded by the episode; placing beside something, which needs positions, cannot be grounded at all.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from agent import lexicon as lx
from agent.parsing import NounPhrase, Step

# region-name suffix → kind. LIBERO names regions <object>_<n>_<suffix>.
_REGION_KINDS = (
    ("_top_region", "drawer"), ("_middle_region", "drawer"), ("_bottom_region", "drawer"),
    ("_top_side", "surface"), ("_cook_region", "surface"), ("_heating_region", "container"),
    ("_contain_region", "container"),
)


@dataclass
class SceneObject:
    name: str
    category: str
    position: NDArray[np.float64]
    on: str | None = None  # object/region it rests on
    inside: str | None = None  # region it is inside


@dataclass
class Region:
    name: str
    owner: str  # the object it belongs to ("" for a table region)
    kind: str  # drawer | surface | container | table
    level: str | None = None
    state: str | None = None  # open / partly_open / closed for drawers, by the fixture's model
    position: NDArray[np.float64] | None = None
    leaning: str | None = None  # open / partly_open / closed, coarse: what "the open drawer" means


@dataclass
class Scene:
    objects: dict[str, SceneObject]
    regions: dict[str, Region] = field(default_factory=dict)
    articulated: dict[str, str] = field(default_factory=dict)  # object -> "open"/"closed"/"on"/"off"
    blind: bool = False  # names only (no scene description): no positions, relations or part states


STACKABLE = ("akita_black_bowl", "white_bowl", "plate")
# a placement beside a reference: the direction (world xy) the zone must lie in from it; None: any side
SIDES: dict[str, tuple[float, float] | None] = {
    "right_of": (0.0, 1.0), "left_of": (0.0, -1.0), "front_of": (1.0, 0.0), "behind": (-1.0, 0.0), "next_to": None}
BESIDE_MIN_COS = 0.7  # how squarely on that side a zone must be (within ~45 degrees)
BESIDE_MAX_DIST = 0.45  # and how far from the reference it may be (m)
FREE_RADIUS = 0.05  # a zone with another object this close to its centre is taken


class GroundingError(ValueError):
    """A phrase matches nothing in the scene (or too little); the message says which."""


def _is_a(category: str, wanted: str | None) -> bool:
    """'akita_black_bowl' is a 'bowl' (a generic head noun) and an 'akita_black_bowl'."""
    return wanted is not None and (category == wanted or category.endswith("_" + wanted))


def category_of(name: str) -> str:
    head, _, tail = name.rpartition("_")
    return head if tail.isdigit() else name


def region_kind(name: str) -> tuple[str, str | None]:
    for suffix, kind in _REGION_KINDS:
        if name.endswith(suffix):
            if kind == "drawer" and "cabinet" not in name:
                return "surface", None  # e.g. wine_rack_1_top_region: a place on top, not a drawer
            level = suffix.split("_")[1] if kind == "drawer" else None
            return kind, level
    return "table", None


@dataclass(frozen=True)
class GroundedStep:
    skill: str
    obj: str
    target: str | None
    instruction: str


class Grounder:
    """Resolves phrases step by step, remembering what was mentioned ("remaining", "the drawer")."""

    def __init__(self, scene: Scene, guess: random.Random | None = None):
        self.scene = scene
        self.guess = guess or random.Random(0)  # a blind scene's guesses
        self.mentioned: list[str] = []
        self.last_drawer: str | None = None
        # "the open drawer" is the one pulled out, even where its model still calls it partly open. A blind
        # scene knows no state: nothing is inserted before putting into a drawer.
        self.drawer_state = {} if scene.blind else {
            r.name: r.leaning or r.state for r in scene.regions.values() if r.kind == "drawer"}

    # ----- objects ----------------------------------------------------------------------------
    def objects(self, np_: NounPhrase) -> list[str]:
        if np_.name is not None:
            if np_.name not in self.mentioned:
                self.mentioned.append(np_.name)
            return [np_.name]
        if np_.part is not None:
            return [self.part(np_)]
        cands = [o for o in self.scene.objects.values() if _is_a(o.category, np_.category)]
        if not cands and np_.category:
            word = np_.category.split("_")[-1]
            cands = [o for o in self.scene.objects.values() if word in o.category.split("_")]
        if not cands:
            raise GroundingError(f"no {np_.text!r} in the scene (objects: {', '.join(sorted(self.scene.objects))})")
        if self.scene.blind:
            return self._blind_choice(np_, sorted(cands, key=lambda o: o.name))
        for rel, where in np_.constraints:
            cands = self._filter_by_relation(cands, rel, where)
            if not cands:
                raise GroundingError(f"nothing matches {np_.text!r}: no {np_.category} {rel} {where.text!r}")
        mods = set(np_.modifiers)
        ys = {o.name: float(o.position[1]) for o in cands}
        if "remaining" in mods or "other" in mods:
            chosen = [o.name for o in cands if o.name not in self.mentioned]
        elif "middle" in mods:
            chosen = [self._middle(cands)]
        elif "side" in mods:
            mid = self._middle(cands) if len(cands) > 1 else None
            side = [o for o in cands if o.name != mid]
            chosen = [max(side, key=lambda o: abs(o.position[1] - self._table_center_y())).name] if side else []
        elif mods & {"left", "leftmost"}:
            chosen = [min(cands, key=lambda o: ys[o.name]).name]
        elif mods & {"right", "rightmost"}:
            chosen = [max(cands, key=lambda o: ys[o.name]).name]
        elif mods & {"back", "rear", "near"}:
            chosen = [min(cands, key=lambda o: o.position[0]).name]
        elif mods & {"front", "far"}:
            chosen = [max(cands, key=lambda o: o.position[0]).name]
        elif np_.plural or np_.count:
            chosen = sorted(o.name for o in cands)
            if np_.count and np_.count > 0:
                if len(chosen) < np_.count:
                    raise GroundingError(f"{np_.text!r} needs {np_.count}, the scene has {len(chosen)}")
                chosen = chosen[: np_.count]
        else:
            # a definite singular: prefer one not yet used, nearest the robot if several
            fresh = [o for o in cands if o.name not in self.mentioned] or cands
            chosen = [sorted(fresh, key=lambda o: (o.position[0], o.name))[0].name]
        if not chosen:
            raise GroundingError(f"nothing left for {np_.text!r}")
        self.mentioned += [c for c in chosen if c not in self.mentioned]
        return chosen

    def _blind_choice(self, np_: NounPhrase, cands: list[SceneObject]) -> list[str]:
        """Without positions or relations: all of a plural, the not yet mentioned for "remaining"/"other",
        else one guessed among the not yet mentioned (a relation or a spatial word cannot be checked)."""
        fresh = [o.name for o in cands if o.name not in self.mentioned]
        mods = set(np_.modifiers)
        if "remaining" in mods or "other" in mods:
            chosen = fresh
        elif np_.plural or np_.count:
            chosen = [o.name for o in cands][: np_.count or None]
            if np_.count and len(chosen) < np_.count:
                raise GroundingError(f"{np_.text!r} needs {np_.count}, the scene has {len(chosen)}")
        else:
            chosen = [self.guess.choice(fresh or [o.name for o in cands])]
        if not chosen:
            raise GroundingError(f"nothing left for {np_.text!r}")
        self.mentioned += [c for c in chosen if c not in self.mentioned]
        return chosen

    def _middle(self, cands: list[SceneObject]) -> str:
        if len(cands) >= 3:
            order = sorted(cands, key=lambda o: o.position[1])
            return order[len(order) // 2].name
        return min(cands, key=lambda o: abs(o.position[1] - self._table_center_y())).name

    def _table_center_y(self) -> float:
        return 0.0

    def _filter_by_relation(self, cands: list[SceneObject], rel: str, where: NounPhrase) -> list[SceneObject]:
        if where.part is not None:
            place = {self.part(where)}
        else:
            owners = {o.name for o in self.scene.objects.values() if _is_a(o.category, where.category)}
            place = owners | {r.name for r in self.scene.regions.values() if r.owner in owners}
        if rel == "on":
            return [o for o in cands if o.on in place]
        if rel in ("in", "from"):
            return [o for o in cands if o.inside in place or o.on in place]
        return cands

    # ----- parts and destinations -----------------------------------------------------------
    def part(self, np_: NounPhrase) -> str:
        all_drawers = [r for r in self.scene.regions.values() if r.kind == "drawer"]
        drawers = [r for r in all_drawers if np_.category is None or category_of(r.owner) == np_.category]
        if not drawers and np_.category is not None:
            # "the cabinet" names the scene's cabinet, whatever it is made of (libero_10's white cabinet)
            head = np_.category.rsplit("_", 1)[-1]
            drawers = [r for r in all_drawers if _is_a(category_of(r.owner), head)]
        if np_.part in ("top", "middle", "bottom"):
            hits = [r for r in drawers if r.level == np_.part]
        elif np_.state is not None and self.scene.blind:
            hits = [r for r in drawers if r.name == self.last_drawer] or (
                [self.guess.choice(drawers)] if drawers else []
            )
        elif np_.state is not None:
            hits = [r for r in drawers if self.drawer_state.get(r.name) == np_.state]
            if self.last_drawer and any(r.name == self.last_drawer for r in hits):
                hits = [r for r in hits if r.name == self.last_drawer]
        elif self.last_drawer is not None:
            hits = [r for r in drawers if r.name == self.last_drawer]
        else:
            hits = drawers
        if len(hits) != 1:
            raise GroundingError(f"{np_.text!r} matches {len(hits)} drawers "
                                 f"({', '.join(r.name for r in hits) or 'none'})")
        self.last_drawer = hits[0].name
        return hits[0].name

    def destination(self, relation: str, np_: NounPhrase, moving: str) -> tuple[str, str]:
        """(skill, target) for putting something on/in the phrase's object, or beside it."""
        if relation in SIDES:
            return "pick_place_on", self.beside(relation, np_, moving)
        if np_.part is not None:
            return "pick_place_in", self.part(np_)
        if np_.name is not None and np_.name in self.scene.regions:
            kind = self.scene.regions[np_.name].kind
            return ("pick_place_in" if kind in ("drawer", "container") else "pick_place_on"), np_.name
        owners = [o for o in self.objects(np_) if o != moving]
        self.mentioned = [m for m in self.mentioned if m not in owners]  # a destination is not "used up"
        if not owners:
            raise GroundingError(f"no destination {np_.text!r}")
        owner = owners[0]
        regions = [r for r in self.scene.regions.values() if r.owner == owner]
        if relation == "in":
            inner = [r for r in regions if r.kind == "container"]
            if inner:
                return "pick_place_in", inner[0].name
            # no containment region (a pan, a bowl): "in" is resting on it, LIBERO's On(item, pan)
            return "pick_place_on", owner
        surface = [r for r in regions if r.kind == "surface"]
        if surface and category_of(owner) in lx.SURFACE_REGION_FIXTURES:
            return "pick_place_on", surface[0].name
        return "pick_place_on", owner

    def beside(self, relation: str, np_: NounPhrase, moving: str) -> str:
        """The table zone of the scene map where "``relation`` the phrase's object" is: free (no other object
        on it), on that side of the reference (within ~45 degrees) and, among those, the nearest to it."""
        if self.scene.blind:
            raise GroundingError(f"placing {relation.replace('_', ' ')} {np_.text!r} needs where things are: "
                                 "no scene description")
        refs = [o for o in self.objects(np_) if o != moving]
        self.mentioned = [m for m in self.mentioned if m not in refs]
        if not refs:
            raise GroundingError(f"no {np_.text!r} to place beside")
        ref = self.scene.objects[refs[0]].position[:2] if refs[0] in self.scene.objects else None
        if ref is None:
            raise GroundingError(f"{refs[0]!r} has no perceived position")
        others = [o.position[:2] for o in self.scene.objects.values() if o.name != moving]
        side = SIDES[relation]
        best: tuple[float, str] | None = None
        for r in self.scene.regions.values():
            if r.kind != "table" or r.position is None:
                continue
            at = np.asarray(r.position[:2], float)
            d = at - ref
            dist = float(np.linalg.norm(d))
            if dist < FREE_RADIUS or dist > BESIDE_MAX_DIST:
                continue  # the reference's own zone, or too far to be beside it
            if any(np.linalg.norm(at - p) < FREE_RADIUS for p in others):
                continue
            cos = 1.0 if side is None else float(np.dot(d, side)) / dist
            if cos >= BESIDE_MIN_COS and (best is None or dist * (2.0 - cos) < best[0]):
                best = (dist * (2.0 - cos), r.name)
        if best is None:
            raise GroundingError(f"no free zone of the table's map {relation.replace('_', ' ')} {np_.text!r}")
        return best[1]

    def articulated(self, action: str, np_: NounPhrase) -> str:
        if np_.part is not None and np_.part != "door":
            return self.part(np_)
        return self.objects(np_)[0]


def ground(steps: list[Step], scene: Scene, guess: random.Random | None = None) -> list[GroundedStep]:
    """Steps → grounded subtasks in order, with the prerequisite steps the scene demands inserted
    (a closed drawer is opened before something is put into it). ``guess`` settles a blind scene's
    ambiguous references."""
    g = Grounder(scene, guess)
    out: list[GroundedStep] = []
    for step in steps:
        if step.action in ("open", "close", "turn_on", "turn_off"):
            target = g.articulated(step.action, step.obj)
            out.append(GroundedStep(step.action, target, None, subtask_phrase(step.action, target)))
            if target in g.drawer_state:
                g.drawer_state[target] = "open" if step.action == "open" else "closed"
            continue
        if step.action == "swap":
            raise GroundingError("swap steps are expanded by the planner (agent.planning), not grounded here")
        assert step.dest is not None and step.relation is not None
        movers = g.objects(step.obj)
        previous: str | None = None
        for obj in movers:
            skill, target = g.destination(step.relation, step.dest, obj)
            if (previous is not None and target in scene.objects and category_of(obj) in STACKABLE
                    and category_of(previous) in STACKABLE):
                target = previous  # two bowls do not both fit flat on one plate: stack the second
            previous = obj
            if target in g.drawer_state and g.drawer_state[target] != "open":
                out.append(GroundedStep("open", target, None, subtask_phrase("open", target)))
                g.drawer_state[target] = "open"
            out.append(GroundedStep(skill, obj, target, subtask_phrase(skill, obj, target)))
    return out


def _pretty(name: str) -> str:
    base = category_of(name) if not any(name.endswith(s) for s, _ in _REGION_KINDS) else name
    for suffix, _ in _REGION_KINDS:
        if name.endswith(suffix):
            kind = region_kind(name)[0]  # a wine rack's top_region is a place on top, not a drawer
            owner = category_of(name[: -len(suffix)])
            word = {"drawer": f"{suffix.split('_')[1]} drawer of the", "surface": "top of the",
                    "container": "inside of the"}[kind]
            if suffix == "_cook_region":
                return "the " + owner.replace("flat_", "").replace("_", " ")
            return f"the {word} {owner.replace('wooden_', '').replace('_', ' ')}"
    return "the " + base.replace("akita_black_", "black ").replace("glazed_rim_porcelain_", "").replace(
        "chefmate_8_frypan", "frying pan").replace("_", " ")


def subtask_phrase(skill: str, obj: str, target: str | None = None) -> str:
    """A LIBERO-style instruction for a subtask (what language-conditioned policies were trained on)."""
    if skill == "open":
        return f"open {_pretty(obj)}"
    if skill == "close":
        return f"close {_pretty(obj)}"
    if skill == "turn_on":
        return f"turn on {_pretty(obj)}"
    if skill == "turn_off":
        return f"turn off {_pretty(obj)}"
    prep = "in" if skill == "pick_place_in" else "on"
    return f"put {_pretty(obj)} {prep} {_pretty(target or '')}"


def scene_from_description(desc: dict[str, Any]) -> Scene:
    """Build the agent's Scene from the describe_scene tool's structured result."""
    objects: dict[str, SceneObject] = {}
    for o in desc.get("objects", []):
        objects[o["name"]] = SceneObject(
            name=o["name"], category=o.get("category") or category_of(o["name"]),
            position=np.asarray(o["position"], dtype=float), on=o.get("on"), inside=o.get("inside"))
    regions: dict[str, Region] = {}
    for r in desc.get("regions", []):
        kind, level = region_kind(r["name"])
        regions[r["name"]] = Region(r["name"], r.get("owner") or "", r.get("kind") or kind, r.get("level") or level,
                                    r.get("state"), np.asarray(r["position"]) if r.get("position") else None,
                                    leaning=r.get("leaning"))
    return Scene(objects, regions, {k: v for k, v in desc.get("articulated", {}).items()})


def opener_of(region: str, scene: Scene) -> str | None:
    """What an ``open`` subtask names to open ``region``: a drawer region itself, else its articulated
    owner (a microwave); None when the scene describes nothing that opens."""
    r = scene.regions.get(region)
    if r is None:
        return None
    if r.kind == "drawer":
        return region
    return r.owner if r.owner in scene.articulated else None
