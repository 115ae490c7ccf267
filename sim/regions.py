"""The names the scene's regions go by outside the simulator: their fixture's own, or a neutral one.

A BDDL file names two kinds of region. A fixture's or object's own site (``top_region`` of a cabinet,
``cook_region`` of a stove, ``contain_region`` of a tray) comes from that object's model and is the
same in every task: it keeps its name (``wooden_cabinet_1_top_region``). A zone of the workspace
(a region with ``:ranges`` on the table) is named by the task's author, often after what starts
there or what the goal puts there (``left_bowl_init_region``, ``popcorn_init_region``,
``between_plate_ramekin_region``, ``plate_right_region``): read by an agent, such a name answers the
referring expression the instruction asks it to ground. Those zones are renamed
``<workspace>_zone_<k>``, numbered by where they lie (left to right, then back to front: y, then x,
LIBERO's left being -y), which perception's map of the table shows anyway.

Only names change: the simulator keeps LIBERO's names, and a session translates at its boundary
(``LiberoSession.region_names``, ``region_positions``, ``evaluate``). This module imports nothing
heavy, so the names of every task can be computed from its BDDL file without building a scene.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

ZONE = "zone"
_NEUTRAL = re.compile(r"^(?P<workspace>[a-z][a-z0-9_]*)_zone_(?P<k>\d+)$")


def public_names(regions: Mapping[str, Mapping[str, Any]]) -> dict[str, str]:
    """Site name -> the name tools show, for a parsed problem's ``regions`` (LIBERO's
    ``parsed_problem["regions"]``: each site's ``target`` and ``ranges``)."""
    out = {name: name for name, r in regions.items() if not r.get("ranges")}
    zones: dict[str, list[tuple[float, float, str]]] = {}
    for name, r in regions.items():
        if r.get("ranges"):
            x0, y0, x1, y1 = (float(v) for v in r["ranges"][0])
            zones.setdefault(str(r["target"]), []).append(((y0 + y1) / 2, (x0 + x1) / 2, name))
    for workspace, members in zones.items():
        for k, (_, _, name) in enumerate(sorted(members), 1):
            out[name] = f"{workspace}_{ZONE}_{k}"
    return out


def is_zone(name: str) -> bool:
    """Whether a public region name is a neutral workspace zone."""
    return _NEUTRAL.match(name) is not None
