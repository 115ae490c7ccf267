"""Plan-level rewrites before grounding: a swap becomes three moves through a free buffer spot.

"Switch the position of A and B": A's and B's places are the table regions that contain them (from
the scene description); A goes to a free region first, then B to A's place, then A to B's place.
"""

from __future__ import annotations

import numpy as np

from agent.grounding import Grounder, GroundingError, Scene
from agent.parsing import NounPhrase, Step


def _region_of(scene: Scene, obj: str) -> str:
    o = scene.objects[obj]
    if o.on in scene.regions and scene.regions[o.on].kind == "table":
        return o.on
    tables = [r for r in scene.regions.values() if r.kind == "table" and r.position is not None]
    if not tables:
        raise GroundingError(f"cannot tell where {obj} stands: the scene description lists no table regions")
    return min(tables, key=lambda r: float(np.linalg.norm(r.position[:2] - o.position[:2]))).name  # type: ignore[index]


def _free_region(scene: Scene, taken: set[str]) -> str:
    occupied = {_region_of(scene, o) for o in scene.objects if scene.objects[o].position[2] < 1.2} if any(
        r.kind == "table" for r in scene.regions.values()) else set()
    free = sorted(r.name for r in scene.regions.values() if r.kind == "table" and r.name not in occupied | taken)
    if not free:
        raise GroundingError("no free table region to use as a buffer for the swap")
    return free[0]


def expand_swaps(steps: list[Step], scene: Scene) -> list[Step]:
    out: list[Step] = []
    g = Grounder(scene)  # a scratch grounder: the swap's objects are grounded here
    for step in steps:
        if step.action != "swap":
            out.append(step)
            continue
        assert step.obj2 is not None
        a = g.objects(step.obj)[0]
        b = g.objects(step.obj2)[0]
        ra, rb = _region_of(scene, a), _region_of(scene, b)
        buf = _free_region(scene, {ra, rb})
        na, nb = NounPhrase(a, name=a), NounPhrase(b, name=b)
        out += [
            Step("place", na, "on", NounPhrase(buf, name=buf), clause=step.clause),
            Step("place", nb, "on", NounPhrase(ra, name=ra), clause=step.clause),
            Step("place", na, "on", NounPhrase(rb, name=rb), clause=step.clause),
        ]
    return out
