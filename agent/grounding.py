"""Ground parsed steps in the perceived scene: noun phrases → object and region names → Subtasks.

The scene is what the scene-description tool returns (perception only): objects with estimated poses,
boxes and support relations, the fixtures' named parts with their state, and the table. The agent never
sees the task's BDDL goal.

Spatial words follow LIBERO's convention, the view of its agentview camera, which faces the robot
from across the table: "left" is −y, "right" +y, "front" is toward the camera (+x: LIBERO's
stove_front_region lies +x of the stove), "back" or "behind" toward the robot (−x); "near" and "far" are
said of the robot (near: −x). Among the candidates a phrase leaves, a position word picks the extreme
along its axis; "middle" the one between the others along the axis they spread most (of two, the one
nearer the table's centre); "side" the ones that are not the middle. Size words compare perceived
boxes (footprint for big/small, height for tall/short). A part's position ("the top drawer", "the left
compartment") is read from where the fixture's parts are, not from their names. Nothing is chosen by
name order: a phrase that still fits several objects is an error naming them.

A placement beside something ("to the right of the plate") goes to a free zone of the table's map on that
side of it; "in/on" a fixture goes to the region its lexicon entry names (a stove's cook region, a
cabinet's top, a basket's inside); several nesting things put on one object (both bowls on the
microwave) are stacked, largest at the bottom.

Without the scene-description tool (the "no understanding" ablation) the agent has only the object names
start_session returns: ``agent.blind.blind_scene`` builds a Scene of names, with the fixtures' parts from
the lexicon and no positions, relations or states. A referring expression the instruction alone does not
settle ("the middle bowl" among three) is then a guess, uniform over the candidates and seeded by the
episode; placing beside something, which needs positions, cannot be grounded at all.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from agent.lexicon import Part, lexicon
from agent.parsing import NounPhrase, Relation, Step

# region-name suffix → kind, for the LIBERO-style phrase a subtask is told in (see subtask_phrase)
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
    box: NDArray[np.float64] | None = None  # (2, 3) perceived extent about its position


@dataclass
class Region:
    name: str
    owner: str  # the object it belongs to ("" for a table region)
    kind: str  # drawer | surface | container | table
    level: str | None = None
    state: str | None = None  # open / partly_open / closed for drawers, by the fixture's model
    position: NDArray[np.float64] | None = None
    leaning: str | None = None  # open / partly_open / closed, coarse: what "the open drawer" means
    part: Part | None = None  # what the owner's lexicon entry says this region is
    sweep: NDArray[np.float64] | None = None  # (4, 2): a drawer's table-plane rectangle when fully open


def _at(region: Region) -> NDArray[np.float64]:
    """A region's position where the caller has checked it is perceived."""
    assert region.position is not None
    return region.position


@dataclass
class Scene:
    objects: dict[str, SceneObject]
    regions: dict[str, Region] = field(default_factory=dict)
    articulated: dict[str, str] = field(default_factory=dict)  # object -> "open"/"closed"/"on"/"off"
    blind: bool = False  # names only (no scene description): no positions, relations or part states
    table: NDArray[np.float64] | None = None  # where the table's origin is (xy), when perceived


# a placement beside a reference: the direction (world xy) the zone must lie in from it; None: any side
SIDES: dict[str, tuple[float, float] | None] = {
    "right_of": (0.0, 1.0), "left_of": (0.0, -1.0), "front_of": (1.0, 0.0), "behind": (-1.0, 0.0), "next_to": None}
BESIDE_MIN_COS = 0.7  # how squarely on that side a zone must be (within ~45 degrees)
BESIDE_MAX_DIST = 0.45  # and how far from the reference it may be (m)
FREE_RADIUS = 0.05  # a zone with another object this close to its centre is taken
TIE = 0.01  # m: two candidates closer than this along a position word's axis cannot be told apart
# axis and sign of each position word (x toward the camera, y to the right)
_EXTREMES = {"left": (1, -1), "right": (1, 1), "front": (0, 1), "back": (0, -1), "near": (0, -1), "far": (0, 1),
             "top": (2, 1), "bottom": (2, -1)}


class GroundingError(ValueError):
    """A phrase matches nothing in the scene (or too little, or too much); the message says which."""


def category_of(name: str) -> str:
    head, _, tail = name.rpartition("_")
    return head if tail.isdigit() else name


def region_part(name: str, owner: str) -> Part | None:
    """What the owner's lexicon entry says a region is, by its name after the owner's."""
    cat = lexicon().categories.get(category_of(owner)) if owner else None
    if cat is None or not name.startswith(owner + "_"):
        return None
    return cat.part(name[len(owner) + 1:])


def region_kind(name: str, owner: str | None = None) -> tuple[str, str | None]:
    """(kind, level) of a region: a drawer, a surface one puts things on, a container, or a table zone."""
    owner = owner if owner is not None else _owner_of(name)
    part = region_part(name, owner) if owner else None
    if part is not None:
        if part.noun == "drawer":
            return "drawer", part.level
        return ("container" if part.holds_inside else "surface"), part.level
    return "table", None


def _owner_of(name: str) -> str:
    """The fixture instance a region name starts with ('wooden_cabinet_1_top_region' → 'wooden_cabinet_1')."""
    parts = name.split("_")
    for k in range(len(parts) - 1, 0, -1):
        if parts[k - 1].isdigit() and "_".join(parts[:k - 1]) in lexicon().categories:
            return "_".join(parts[:k])
    return ""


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
        self.lex = lexicon()
        self.guess = guess or random.Random(0)  # a blind scene's guesses
        self.mentioned: list[str] = []
        self.last_part: dict[str, str] = {}  # part noun -> the region last named by it ("the drawer")
        self.stacks: dict[str, str] = {}  # object -> the nesting object the plan put it on
        # "the open drawer" is the one pulled out, even where its model still calls it partly open. A blind
        # scene knows no state: nothing is inserted before putting into a drawer.
        self.drawer_state = {} if scene.blind else {
            r.name: r.leaning or r.state for r in scene.regions.values() if r.kind == "drawer"}

    @property
    def last_drawer(self) -> str | None:
        return self.last_part.get("drawer")

    # ----- objects ----------------------------------------------------------------------------
    def candidates(self, np_: NounPhrase) -> list[SceneObject]:
        """The scene's objects of the categories the phrase allows; of several categories, those whose
        usual noun the phrase used ("the cabinet" is the wooden cabinet before the shelf LIBERO also calls
        a cabinet)."""
        present = [o for o in self.scene.objects.values() if o.category in np_.categories]
        if not present:
            raise GroundingError(f"no {np_.text!r} in the scene (objects: {', '.join(sorted(self.scene.objects))})")
        rank = {o.name: self.lex.noun_rank.get((np_.head or "", o.category), 99) for o in present}
        best = min(rank.values())
        return sorted((o for o in present if rank[o.name] == best), key=lambda o: o.name)

    def objects(self, np_: NounPhrase) -> list[str]:
        if np_.name is not None:
            if np_.name not in self.mentioned:
                self.mentioned.append(np_.name)
            return [np_.name]
        if np_.part is not None and np_.part != "door":
            return [self.part(np_)]
        if np_.part == "door":
            return self.objects(np_.owner) if np_.owner is not None else self._doors(np_)
        cands = self.candidates(np_)
        if self.scene.blind:
            return self._blind_choice(np_, cands)
        for rel in np_.constraints:
            cands = self._filter(cands, rel, np_)
        if np_.table is not None:
            cands = [self._table_pick(cands, np_.table)]
        chosen = self._select(np_, cands)
        self.mentioned += [c for c in chosen if c not in self.mentioned]
        return chosen

    def _doors(self, np_: NounPhrase) -> list[str]:
        doors = [o.name for o in self.scene.objects.values()
                 if (c := self.lex.categories.get(o.category)) is not None and c.door]
        if len(doors) != 1:
            raise GroundingError(f"{np_.text!r} matches {len(doors)} doors ({', '.join(doors) or 'none'})")
        return doors

    def _select(self, np_: NounPhrase, cands: list[SceneObject]) -> list[str]:
        if np_.remaining:
            cands = [o for o in cands if o.name not in self.mentioned]
        for mod in np_.modifiers:
            cands = self._by_word(cands, mod, np_)
        if np_.plural or np_.count:
            names = [o.name for o in cands]
            if np_.count and np_.count > 0:
                if len(names) != np_.count:
                    raise GroundingError(f"{np_.text!r} needs {np_.count}, the scene has {len(names)}")
            if not names:
                raise GroundingError(f"nothing left for {np_.text!r}")
            return names
        if len(cands) > 1 and not np_.modifiers:
            fresh = [o for o in cands if o.name not in self.mentioned]
            cands = fresh if len(fresh) == 1 else cands
        if len(cands) != 1:
            raise GroundingError(f"{np_.text!r} matches {len(cands)} objects "
                                 f"({', '.join(o.name for o in cands) or 'none'})")
        return [cands[0].name]

    def _by_word(self, cands: list[SceneObject], word: str, np_: NounPhrase) -> list[SceneObject]:
        """The candidates a position or size word leaves."""
        if len(cands) <= 1:
            return cands
        if word == "middle":
            return [self._middle(cands)]
        if word == "side":
            mid = self._middle(cands)
            side = [o for o in cands if o.name != mid.name]
            if len(side) > 1 and not (np_.plural or np_.count):
                centre = self._table_xy(cands)
                side = [max(side, key=lambda o: float(np.linalg.norm(o.position[:2] - centre)))]
            return side
        if word in _EXTREMES:
            axis, sign = _EXTREMES[word]
            ordered = sorted(cands, key=lambda o: sign * float(o.position[axis]), reverse=True)
            if abs(float(ordered[0].position[axis] - ordered[1].position[axis])) < TIE:
                raise GroundingError(f"{np_.text!r}: {ordered[0].name} and {ordered[1].name} are as {word}")
            return ordered[:1]
        if word in ("large", "small", "tall", "short"):
            sizes = {o.name: self._size(o, "height" if word in ("tall", "short") else "footprint") for o in cands}
            ordered = sorted(cands, key=lambda o: sizes[o.name], reverse=word in ("large", "tall"))
            if abs(sizes[ordered[0].name] - sizes[ordered[1].name]) < 1e-4:
                raise GroundingError(f"{np_.text!r}: {ordered[0].name} and {ordered[1].name} are the same size")
            return ordered[:1]
        raise GroundingError(f"cannot ground {word!r} in {np_.text!r}")

    def _size(self, o: SceneObject, measure: str) -> float:
        if o.box is None:
            raise GroundingError(f"{o.name} has no perceived size")
        ext = np.asarray(o.box[1], float) - np.asarray(o.box[0], float)
        return float(ext[2]) if measure == "height" else float(ext[0] * ext[1])

    def _middle(self, cands: list[SceneObject]) -> SceneObject:
        if len(cands) >= 3:
            pos = np.array([o.position[:2] for o in cands])
            axis = int(np.argmax(np.ptp(pos, axis=0)))
            return sorted(cands, key=lambda o: float(o.position[axis]))[len(cands) // 2]
        centre = self._table_xy(cands)
        return min(cands, key=lambda o: float(np.linalg.norm(o.position[:2] - centre)))

    def _table_xy(self, cands: list[SceneObject]) -> NDArray[np.float64]:
        """The table's centre: its perceived origin; unperceived, a point on the robot's axis (LIBERO
        centres every table on it) level with the candidates."""
        if self.scene.table is not None:
            return np.asarray(self.scene.table[:2], float)
        return np.array([float(np.mean([o.position[0] for o in cands])), 0.0])

    def _table_pick(self, cands: list[SceneObject], where: str) -> SceneObject:
        if where != "middle":
            raise GroundingError(f"cannot ground 'the {where} of the table'")
        centre = self._table_xy(cands)
        return min(cands, key=lambda o: float(np.linalg.norm(o.position[:2] - centre)))

    def _blind_choice(self, np_: NounPhrase, cands: list[SceneObject]) -> list[str]:
        """Without positions or relations: all of a plural, the not yet mentioned for "remaining"/"other",
        else one guessed among the not yet mentioned (a relation or a spatial word cannot be checked)."""
        fresh = [o.name for o in cands if o.name not in self.mentioned]
        if np_.remaining:
            chosen = fresh
        elif np_.plural or np_.count:
            chosen = [o.name for o in cands][: np_.count if np_.count and np_.count > 0 else None]
            if np_.count and np_.count > 0 and len(chosen) < np_.count:
                raise GroundingError(f"{np_.text!r} needs {np_.count}, the scene has {len(chosen)}")
        elif len(cands) == 1:
            chosen = [cands[0].name]
        else:
            chosen = [self.guess.choice(fresh or [o.name for o in cands])]
        if not chosen:
            raise GroundingError(f"nothing left for {np_.text!r}")
        self.mentioned += [c for c in chosen if c not in self.mentioned]
        return chosen

    # ----- relations that describe an object ----------------------------------------------------
    def _places(self, ref: NounPhrase) -> tuple[set[str], list[NDArray[np.float64]]]:
        """The names something on/in ``ref`` rests on, and where ``ref`` is."""
        if ref.part is not None and ref.part != "door":
            name = self.part(ref)
            r = self.scene.regions[name]
            return {name}, [r.position] if r.position is not None else []
        owners = [o for o in self.candidates(ref)]
        if ref.modifiers or ref.constraints or ref.table:
            owners = [self.scene.objects[n] for n in self._quiet(ref)]
        names = {o.name for o in owners} | {r.name for r in self.scene.regions.values()
                                            if r.owner in {o.name for o in owners}}
        return names, [o.position for o in owners]

    def _quiet(self, np_: NounPhrase) -> list[str]:
        """Ground a reference object without counting it as mentioned ("the bowl next to the plate" does
        not use up the plate)."""
        saved = list(self.mentioned)
        try:
            return self.objects(np_)
        finally:
            self.mentioned = saved

    def _filter(self, cands: list[SceneObject], rel: Relation, np_: NounPhrase) -> list[SceneObject]:
        if rel.rel == "between":
            a, b = (self._positions(r) for r in rel.refs)
            return [self._nearest_segment(cands, a, b, np_)]
        names, where = self._places(rel.refs[0])
        if rel.rel in ("on",):
            out = [o for o in cands if o.on in names or o.inside in names]
        elif rel.rel in ("in", "from"):
            out = [o for o in cands if o.inside in names or o.on in names]
        elif rel.rel in SIDES:
            out = self._beside_ref(cands, rel.rel, names, where)
        elif rel.rel == "under":
            out = [o for o in cands if o.inside in names or o.on in names]
        else:
            raise GroundingError(f"cannot ground {rel.rel.replace('_', ' ')!r} in {np_.text!r}")
        if not out:
            raise GroundingError(f"nothing matches {np_.text!r}: no {np_.head} "
                                 f"{rel.rel.replace('_', ' ')} {rel.refs[0].text!r}")
        return out

    def _positions(self, ref: NounPhrase) -> NDArray[np.float64]:
        _, where = self._places(ref)
        if len(where) != 1:
            raise GroundingError(f"{ref.text!r} matches {len(where)} objects")
        return np.asarray(where[0][:2], float)

    def _nearest_segment(self, cands: list[SceneObject], a: NDArray[np.float64], b: NDArray[np.float64],
                         np_: NounPhrase) -> SceneObject:
        ab = b - a

        def dist(o: SceneObject) -> float:
            t = float(np.clip(np.dot(o.position[:2] - a, ab) / max(float(np.dot(ab, ab)), 1e-9), 0.0, 1.0))
            return float(np.linalg.norm(o.position[:2] - (a + t * ab)))

        ordered = sorted(cands, key=dist)
        if len(ordered) > 1 and dist(ordered[1]) - dist(ordered[0]) < TIE:
            raise GroundingError(f"{np_.text!r}: {ordered[0].name} and {ordered[1].name} are as near")
        return ordered[0]

    def _beside_ref(self, cands: list[SceneObject], rel: str, names: set[str], where: list[NDArray[np.float64]]
                    ) -> list[SceneObject]:
        """The candidate nearest the reference (on the side said), not resting on or in it."""
        if len(where) != 1:
            raise GroundingError(f"a relation to {len(where)} objects at once")
        ref = np.asarray(where[0][:2], float)
        side = SIDES[rel]
        ok = []
        for o in cands:
            if o.on in names or o.inside in names or o.name in names:
                continue
            d = o.position[:2] - ref
            dist = float(np.linalg.norm(d))
            if side is not None and (dist == 0 or float(np.dot(d, side)) / dist < BESIDE_MIN_COS):
                continue
            ok.append((dist, o))
        ok.sort(key=lambda t: t[0])
        if len(ok) > 1 and ok[1][0] - ok[0][0] < TIE:
            raise GroundingError(f"{ok[0][1].name} and {ok[1][1].name} are as near")
        return [o for _, o in ok[:1]]

    # ----- parts and destinations -----------------------------------------------------------
    def part(self, np_: NounPhrase) -> str:
        """The region a part phrase names: "the top drawer of the cabinet", "the back compartment of the
        caddy", "the cabinet shelf", "the open drawer", "the drawer" (the one last named)."""
        if np_.owner is not None:
            owners = set(self._quiet(np_.owner))
        else:
            owners = {o.name for o in self.scene.objects.values()}
        regions = [r for r in self.scene.regions.values()
                   if r.owner in owners and r.part is not None and r.part.noun == np_.part]
        if not regions and np_.owner is not None:
            raise GroundingError(f"{np_.owner.text!r} has no {np_.part}")
        hits = regions
        if np_.state is not None and not self.scene.blind:
            hits = [r for r in hits if self.drawer_state.get(r.name, r.leaning or r.state) == np_.state]
        if np_.level is not None:
            hits = self._part_at(hits, np_.level)
        if len(hits) > 1:
            last = self.last_part.get(np_.part or "")
            default = [r for r in hits if r.part is not None and r.part.default]
            if last in {r.name for r in hits}:
                hits = [r for r in hits if r.name == last]
            elif len(default) == 1:
                hits = default
            elif self.scene.blind and np_.state is not None:
                hits = [self.guess.choice(sorted(hits, key=lambda r: r.name))]
        if len(hits) != 1:
            raise GroundingError(f"{np_.text!r} matches {len(hits)} {np_.part}s "
                                 f"({', '.join(r.name for r in hits) or 'none'})")
        self.last_part[np_.part or ""] = hits[0].name
        return hits[0].name

    def _part_at(self, regions: list[Region], level: str) -> list[Region]:
        """The parts at a position: from where they are when perceived, else from the lexicon's label."""
        by_owner: dict[str, list[Region]] = {}
        for r in regions:
            by_owner.setdefault(r.owner, []).append(r)
        out = []
        for rs in by_owner.values():
            if self.scene.blind or any(r.position is None for r in rs) or len(rs) < 2:
                out += [r for r in rs if r.part is not None and level in (r.part.level, r.part.side)]
                continue
            if level == "middle":
                if len(rs) >= 3:
                    pos = np.array([r.position for r in rs])
                    axis = int(np.argmax(np.ptp(pos, axis=0)))
                    out.append(sorted(rs, key=lambda r: float(_at(r)[axis]))[len(rs) // 2])
                continue
            axis, sign = _EXTREMES[level]
            ordered = sorted(rs, key=lambda r: sign * float(_at(r)[axis]), reverse=True)
            if abs(float(_at(ordered[0])[axis] - _at(ordered[1])[axis])) >= TIE:
                out.append(ordered[0])
        return out

    def destination(self, relation: str, np_: NounPhrase, moving: str) -> tuple[str, str]:
        """(skill, target) for putting ``moving`` in the relation to the phrase's object."""
        if relation in SIDES or relation == "between":
            return "pick_place_on", self.beside(relation, np_, moving)
        if np_.name is not None:
            if np_.name in self.scene.regions:
                return self._region_skill(self.scene.regions[np_.name]), np_.name
            return "pick_place_on", np_.name
        if np_.part is not None and np_.part != "door":
            region = self.scene.regions[self.part(np_)]
            if relation == "under" or (relation in ("on_top",) and region.part is not None
                                       and region.part.noun in ("drawer", "shelf")):
                return self._fixture_region(region.owner, "under" if relation == "under" else "on_top", np_)
            return self._region_skill(region), region.name
        owners = [o for o in self.objects(np_) if o != moving]
        self.mentioned = [m for m in self.mentioned if m not in owners]  # a destination is not "used up"
        if len(owners) != 1:
            raise GroundingError(f"the destination {np_.text!r} is {len(owners)} objects")
        cat = self.lex.categories.get(category_of(owners[0]))
        if cat is not None and relation in ("on", "to") and np_.head:
            named = [p for p in cat.parts if p.noun == np_.head and p.default]
            if named:  # "on the shelf" of a shelf unit is on its shelf
                return self._fixture_region(owners[0], named[0].suffix, np_)
        return self._fixture_region(owners[0], relation, np_)

    def _fixture_region(self, owner: str, relation: str, np_: NounPhrase) -> tuple[str, str]:
        """What putting something "on/in/on top of/under/to" ``owner`` targets, by its lexicon entry."""
        cat = self.lex.categories.get(category_of(owner))
        suffix: str | None
        if cat is None:
            suffix = None
        elif relation == "under":
            if cat.under is None:
                raise GroundingError(f"nothing is under {np_.text!r} to put things in")
            suffix = cat.under
        elif relation == "on_top":
            suffix = next((p.suffix for p in cat.parts if p.noun == "top"), None) or cat.on
        elif relation == "in":
            suffix = cat.inside
            holding = [p for p in cat.parts if p.holds_inside]
            if suffix is None and len(holding) > 1:
                raise GroundingError(f"'in {np_.text}' could be any of its {len(holding)} "
                                     f"{holding[0].noun}s: say which")
        elif relation == "to":
            suffix = cat.on or cat.inside
        elif relation == "on":
            suffix = cat.on
        else:
            suffix = relation if cat.part(relation) else None
        if suffix is None:
            return "pick_place_on", owner
        name = f"{owner}_{suffix}"
        if name not in self.scene.regions:
            raise GroundingError(f"the scene lists no {suffix.replace('_', ' ')} of {owner}")
        return self._region_skill(self.scene.regions[name]), name

    @staticmethod
    def _region_skill(region: Region) -> str:
        if region.part is not None:
            return "pick_place_in" if region.part.holds_inside else "pick_place_on"
        return "pick_place_in" if region.kind in ("drawer", "container") else "pick_place_on"

    def beside(self, relation: str, np_: NounPhrase, moving: str) -> str:
        """The table zone of the scene map where "``relation`` the phrase's object" is: free (no other object
        on it), on that side of the reference (within ~45 degrees) and, among those, the nearest to it."""
        if self.scene.blind:
            raise GroundingError(f"placing {relation.replace('_', ' ')} {np_.text!r} needs where things are: "
                                 "no scene description")
        others = [o.position[:2] for o in self.scene.objects.values() if o.name != moving]
        if relation == "between":
            return self._between_zone(np_, others)
        refs = [o for o in self.objects(np_) if o != moving]
        self.mentioned = [m for m in self.mentioned if m not in refs]
        if len(refs) != 1:
            raise GroundingError(f"{len(refs)} objects to place beside for {np_.text!r}")
        ref_obj = self.scene.objects.get(refs[0])
        if ref_obj is None:
            raise GroundingError(f"{refs[0]!r} has no perceived position")
        ref = ref_obj.position[:2]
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

    def _between_zone(self, np_: NounPhrase, others: list[NDArray[np.float64]]) -> str:
        """The free table zone nearest the midpoint of the two things said, nearer to it than to either."""
        a, b = (self._positions(r) for r in np_.constraints[0].refs)
        mid, half = (a + b) / 2.0, float(np.linalg.norm(b - a)) / 2.0
        best: tuple[float, str] | None = None
        for r in self.scene.regions.values():
            if r.kind != "table" or r.position is None:
                continue
            at = np.asarray(r.position[:2], float)
            d = float(np.linalg.norm(at - mid))
            if d >= half or any(np.linalg.norm(at - p) < FREE_RADIUS for p in others):
                continue
            if best is None or d < best[0]:
                best = (d, r.name)
        if best is None:
            raise GroundingError(f"no free zone of the table's map {np_.text!r}")
        return best[1]

    def articulated(self, action: str, np_: NounPhrase) -> str:
        if np_.part is not None and np_.part != "door":
            return self.part(np_)
        names = self.objects(np_)
        if len(names) != 1:
            raise GroundingError(f"{np_.text!r} is {len(names)} objects to {action.replace('_', ' ')}")
        cat = self.lex.categories.get(category_of(names[0]))
        if cat is not None and action in ("open", "close") and not cat.door:
            drawers = [p for p in cat.parts if p.noun == "drawer"]
            if drawers:
                raise GroundingError(f"{action} which drawer of {np_.text!r}? it has {len(drawers)}")
        return names[0]

    def movers(self, np_: NounPhrase) -> list[str]:
        """What a placement moves: the phrase's objects, a stack by its bottom object ("them" after
        stacking, "the two bowls" that are one stack now)."""
        names = self.objects(np_)
        if len(names) == 2:
            a, b = names
            if self.stacks.get(a) == b:
                return [b]
            if self.stacks.get(b) == a:
                return [a]
        return names

    def size(self, name: str) -> float:
        o = self.scene.objects.get(name)
        if o is None or o.box is None:
            return 0.0
        ext = np.asarray(o.box[1], float) - np.asarray(o.box[0], float)
        return float(ext[0] * ext[1])


def ground(steps: list[Step], scene: Scene, guess: random.Random | None = None) -> list[GroundedStep]:
    """Steps → grounded subtasks in order, with the prerequisite steps the scene demands inserted
    (a closed drawer is opened before something is put into it). ``guess`` settles a blind scene's
    ambiguous references."""
    g = Grounder(scene, guess)
    lex = lexicon()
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
        movers = g.movers(step.obj)
        nesting = [m for m in movers if (c := lex.categories.get(category_of(m))) is not None and c.nests]
        if len(movers) > 1 and len(nesting) == len(movers):
            # stacked on one place, the largest at the bottom: the only stable stack of two bowls
            movers = sorted(movers, key=lambda m: -g.size(m))
        previous: str | None = None
        for obj in movers:
            skill, target = g.destination(step.relation, step.dest, obj)
            if previous is not None and target in scene.objects and obj in nesting and previous in nesting:
                target = previous  # two bowls do not both fit flat on one plate: stack the second
            previous = obj
            tcat = lex.categories.get(category_of(target)) if target in scene.objects else None
            if tcat is not None and tcat.nests:
                g.stacks[obj] = target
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
                    "container": "inside of the", "table": "top of the"}[kind]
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
            position=np.asarray(o["position"], dtype=float), on=o.get("on"), inside=o.get("inside"),
            box=np.asarray(o["box"], dtype=float) if o.get("box") is not None else None)
    regions: dict[str, Region] = {}
    for r in desc.get("regions", []):
        owner = r.get("owner") or ""
        kind, level = region_kind(r["name"], owner)
        regions[r["name"]] = Region(r["name"], owner, r.get("kind") or kind, r.get("level") or level,
                                    r.get("state"), np.asarray(r["position"]) if r.get("position") else None,
                                    leaning=r.get("leaning"), part=region_part(r["name"], owner),
                                    sweep=np.asarray(r["sweep"], float) if r.get("sweep") else None)
    table = desc.get("table")
    return Scene(objects, regions, {k: v for k, v in desc.get("articulated", {}).items()},
                 table=np.asarray(table["position"], float) if table and table.get("position") else None)


def opener_of(region: str, scene: Scene) -> str | None:
    """What an ``open`` subtask names to open ``region``: a drawer region itself, else its articulated
    owner (a microwave); None when the scene describes nothing that opens."""
    r = scene.regions.get(region)
    if r is None:
        return None
    if r.kind == "drawer":
        return region
    return r.owner if r.owner in scene.articulated else None
