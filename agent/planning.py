"""Plan-level rewrites: a swap becomes three moves through a free buffer spot, and what stands where
a drawer will come out is set aside before the drawer opens.

"Switch the position of A and B": A's and B's places are the table regions that contain them (from
the scene description); A goes to a free region first, then B to A's place, then A to B's place.
When no table region is free, a later independent step that moves some other object off a table
region is done first, and the region it frees is the buffer (what a person would do).

A drawer pulled out over an object leaves the hand no room above it (a top-down grasp of a bowl's
rim meets the drawer's floor), and a low drawer pushes what stands in front of it. So before a
grounded ``open`` of a drawer whose sweep (the scene description's rectangle of where it is when
fully out) reaches an object a later subtask moves, that object is moved to a free surface outside
every sweep the plan opens: a table zone or a fixture's top, the one nearest where it goes next.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from agent.grounding import GroundedStep, Grounder, GroundingError, Region, Scene, SceneObject, subtask_phrase
from agent.parsing import NounPhrase, Step

SWEEP_MARGIN = 0.02  # m: the fingers reach this far past an object's rim; nearer a sweep is in its way
ASIDE_GAP = 0.01  # m: the least gap left between the set-aside object's footprint and another's
ASIDE_SKIPS_BELOW = 0.15  # m: an object this far above or below a spot does not take it (a cabinet under its top)
UNDER_DRAWER = 0.02  # m: an object based below the drawer's interior plus this is in its way
MOVES = ("pick_place_on", "pick_place_in")


def _table_regions(scene: Scene) -> list[Region]:
    return [r for r in scene.regions.values() if r.kind == "table" and r.position is not None]


def _xy_distance(region: Region, position: NDArray[np.float64]) -> float:
    """Table-plane distance from a region to a position; a region with no position is never near."""
    if region.position is None:
        return float("inf")
    return float(np.linalg.norm(region.position[:2] - position[:2]))


def _region_of(scene: Scene, obj: str) -> str | None:
    o = scene.objects[obj]
    if o.on in scene.regions and scene.regions[o.on].kind == "table":
        return o.on
    tables = _table_regions(scene)
    if not tables:
        return None
    best = min(tables, key=lambda r: _xy_distance(r, o.position))
    return best.name if _xy_distance(best, o.position) < 0.12 else None


def _occupied(scene: Scene) -> set[str]:
    return {r for o in scene.objects if (r := _region_of(scene, o)) is not None}


def expand_swaps(steps: list[Step], scene: Scene) -> list[Step]:
    steps = list(steps)
    out: list[Step] = []
    g = Grounder(scene)  # a scratch grounder: the swap's objects and any step moved ahead are grounded here
    k = 0
    while k < len(steps):
        step = steps[k]
        k += 1
        if step.action != "swap":
            out.append(step)
            continue
        assert step.obj2 is not None
        if scene.blind:
            raise GroundingError("a swap needs the table region each object stands in: no scene description")
        a = g.objects(step.obj)[0]
        b = g.objects(step.obj2)[0]
        ra, rb = _region_of(scene, a), _region_of(scene, b)
        if ra is None or rb is None:
            raise GroundingError(f"cannot tell which table region {a if ra is None else b} stands in: the scene "
                                 "description lists no table region near it")
        free = sorted(r.name for r in _table_regions(scene) if r.name not in _occupied(scene) | {ra, rb})
        buf: str | None
        if free:
            buf = free[0]
        else:
            buf = None
            for j in range(k, len(steps)):
                later = steps[j]
                if later.action != "place" or later.obj.plural:
                    continue
                mover = g.objects(later.obj)[0]
                vacated = _region_of(scene, mover) if mover not in (a, b) else None
                if vacated is not None and vacated not in (ra, rb):
                    out.append(replace(later, obj=NounPhrase(mover, name=mover)))  # do it first
                    del steps[j]
                    buf = vacated
                    break
            if buf is None:
                raise GroundingError("no free table region to use as a buffer for the swap")
        na, nb = NounPhrase(a, name=a), NounPhrase(b, name=b)
        out += [
            Step("place", na, "on", NounPhrase(buf, name=buf), clause=step.clause),
            Step("place", nb, "on", NounPhrase(ra, name=ra), clause=step.clause),
            Step("place", na, "on", NounPhrase(rb, name=rb), clause=step.clause),
        ]
    return out


def _radius(o: SceneObject) -> float:
    """An object's table-plane radius from its perceived box (3 cm without one)."""
    if o.box is None:
        return 0.03
    return float(np.max(np.abs(np.asarray(o.box, float)[:, :2])))


def _rect_distance(rect: NDArray[np.float64], p: NDArray[np.float64]) -> float:
    """Table-plane distance from p to a rectangle given by its 4 corners in order (0 inside)."""
    e1, e2 = rect[1] - rect[0], rect[3] - rect[0]
    l1, l2 = float(np.linalg.norm(e1)), float(np.linalg.norm(e2))
    u, v = float(np.dot(p[:2] - rect[0], e1)) / l1, float(np.dot(p[:2] - rect[0], e2)) / l2
    return float(np.hypot(max(0.0, -u, u - l1), max(0.0, -v, v - l2)))


def _in_sweep(drawer: Region, at: NDArray[np.float64], radius: float) -> bool:
    """Whether something of ``radius`` based at ``at`` stands where ``drawer`` comes out: its footprint
    meets the sweep and it stands lower than the drawer's interior (not on the fixture's top)."""
    if drawer.sweep is None or drawer.position is None:
        return False
    return at[2] < drawer.position[2] + UNDER_DRAWER and _rect_distance(drawer.sweep, at) < radius + SWEEP_MARGIN


def _in_way(o: SceneObject, drawer: Region, scene: Scene) -> bool:
    on_fixture = any(r is not None and r in scene.regions and scene.regions[r].owner == drawer.owner
                     for r in (o.on, o.inside))
    return not on_fixture and o.name != drawer.owner and _in_sweep(drawer, o.position, _radius(o))


def _aside_spot(obj: str, toward: NDArray[np.float64] | None, drawers: list[Region], scene: Scene,
                taken: set[str]) -> str | None:
    """A free table zone or fixture top for ``obj`` out of every sweep in ``drawers``, nearest ``toward``
    (where it goes next; its own position when unknown); None when there is none."""
    me = scene.objects[obj]
    r = _radius(me)
    best: tuple[float, str] | None = None
    for reg in scene.regions.values():
        if reg.kind not in ("table", "surface") or reg.position is None or reg.name in taken:
            continue
        at = reg.position
        if any(_in_sweep(d, at, r) for d in drawers):
            continue
        if any(o.name not in (obj, reg.owner) and abs(float(o.position[2] - at[2])) < ASIDE_SKIPS_BELOW
               and float(np.linalg.norm(o.position[:2] - at[:2])) < r + _radius(o) + ASIDE_GAP
               for o in scene.objects.values()):
            continue
        d = float(np.linalg.norm(at[:2] - (me.position if toward is None else toward)[:2]))
        if best is None or (d, reg.name) < best:
            best = (d, reg.name)
    return None if best is None else best[1]


def _where(scene: Scene, name: str | None) -> NDArray[np.float64] | None:
    if name in scene.regions:
        return scene.regions[name].position
    if name in scene.objects:
        return scene.objects[name].position
    return None


def clear_sweeps(plan: list[GroundedStep], scene: Scene) -> tuple[list[GroundedStep], list[dict[str, str]]]:
    """The plan with a set-aside move before each drawer's opening for every object a later subtask moves
    that stands in that drawer's sweep, and what was set aside where (for the trace). A plan with no such
    object, or a blind scene (no sweeps), comes back unchanged; an object with no free spot is left."""
    drawers = [scene.regions[s.obj] for s in plan if s.skill == "open" and s.obj in scene.regions
               and scene.regions[s.obj].sweep is not None]
    if not drawers:
        return plan, []
    taken = {s.target for s in plan if s.target}
    out: list[GroundedStep] = []
    moved: set[str] = set()
    notes: list[dict[str, str]] = []
    for k, step in enumerate(plan):
        drawer = scene.regions.get(step.obj) if step.skill == "open" else None
        if drawer is not None and drawer.sweep is not None:
            for later in plan[k + 1:]:
                o = scene.objects.get(later.obj)
                if later.skill not in MOVES or o is None or later.obj in moved or not _in_way(o, drawer, scene):
                    continue
                spot = _aside_spot(later.obj, _where(scene, later.target), drawers, scene, taken)
                if spot is None:
                    continue
                out.append(GroundedStep("pick_place_on", later.obj, spot,
                                        subtask_phrase("pick_place_on", later.obj, spot)))
                moved.add(later.obj)
                taken.add(spot)
                notes.append({"object": later.obj, "spot": spot, "drawer": drawer.name})
        out.append(step)
    return out, notes
