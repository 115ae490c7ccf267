"""The scene an agent without the understanding tools knows (the "no understanding" ablation): the
object names start_session returns, and each fixture's parts by LIBERO's naming convention
(``lexicon.FIXTURE_PARTS``). Grounding in it (agent/grounding.py) guesses what the instruction alone does
not settle."""

from __future__ import annotations

import numpy as np

from agent import lexicon as lx
from agent.grounding import Region, Scene, SceneObject, category_of, region_kind


def blind_scene(names: list[str]) -> Scene:
    """What an agent without the scene-description tool knows: start_session's object names, and each
    fixture's parts by LIBERO's naming convention. No positions (NaN), relations or states."""
    objects = {n: SceneObject(n, category_of(n), np.full(3, np.nan)) for n in names}
    regions: dict[str, Region] = {}
    for n in names:
        for suffix in lx.FIXTURE_PARTS.get(category_of(n), ()):
            name = f"{n}_{suffix}"
            kind, level = region_kind(name)
            regions[name] = Region(name, n, kind, level)
    doors = {n: "unknown" for n in names if category_of(n) in lx.DOORED_FIXTURES}
    return Scene(objects, regions, doors, blind=True)
