"""The scene an agent without the understanding tools knows (the "no understanding" ablation): the
object names start_session returns, and each fixture's parts as its lexicon entry names them (LIBERO's
convention, ``<fixture>_<n>_<part>``). Grounding in it (agent/grounding.py) guesses what the instruction
alone does not settle."""

from __future__ import annotations

import numpy as np

from agent.grounding import Region, Scene, SceneObject, category_of, region_kind, region_part
from agent.lexicon import lexicon


def blind_scene(names: list[str]) -> Scene:
    """What an agent without the scene-description tool knows: start_session's object names, and each
    fixture's parts by LIBERO's naming convention. No positions (NaN), relations or states."""
    lex = lexicon()
    objects = {n: SceneObject(n, category_of(n), np.full(3, np.nan)) for n in names}
    regions: dict[str, Region] = {}
    for n in names:
        cat = lex.categories.get(category_of(n))
        for part in cat.parts if cat is not None else ():
            name = f"{n}_{part.suffix}"
            kind, level = region_kind(name, n)
            regions[name] = Region(name, n, kind, level, part=region_part(name, n))
    doors = {n: "unknown" for n in names if (c := lex.categories.get(category_of(n))) is not None and c.door}
    return Scene(objects, regions, doors, blind=True)
