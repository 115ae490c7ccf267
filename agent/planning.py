"""Plan-level rewrites before grounding: a swap becomes three moves through a free buffer spot.

"Switch the position of A and B": A's and B's places are the table regions that contain them (from
the scene description); A goes to a free region first, then B to A's place, then A to B's place.
When no table region is free, a later independent step that moves some other object off a table
region is done first, and the region it frees is the buffer (what a person would do).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from agent.grounding import Grounder, GroundingError, Region, Scene
from agent.parsing import NounPhrase, Step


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
