"""The privileged expert's plan for a whole LIBERO task: its BDDL goal -> ordered subtasks.

The expert reads the goal (it is privileged; no agent-facing code may). Each goal predicate is one
subtask of the same skill (On -> pick_place_on, In -> pick_place_in, Open, Close, TurnOn, TurnOff).
Prerequisites the goal leaves implicit come from the scene's own model, never from a task table:

* an In whose region belongs to an articulated part (a drawer's region carries the drawer's joint,
  a microwave's heating region lies behind its door) is preceded by opening that part when the part
  is not open now;
* a Close of a part goes after every In into it (put the bowl in the drawer, then close it);
* a placement whose target is an object another predicate moves goes after that move (stack the left
  bowl on the right one and put the right one in the tray: the right one goes into the tray first).

Otherwise the goal's own order is kept. Predicates that already hold are still planned: the expert
run skips a subtask whose predicate holds when its turn comes (lab/expert/episode.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sim.subtasks import Subtask

_SKILL = {"on": "pick_place_on", "in": "pick_place_in", "open": "open", "close": "close",
          "turnon": "turn_on", "turnoff": "turn_off"}


@dataclass(frozen=True)
class SceneModel:
    """What the plan needs to know about a scene: which movable objects exist, which part (a name the
    Open predicate accepts) a region opens with, and whether that part is open now."""

    objects: frozenset[str]
    opener: dict[str, str]  # container region -> the articulated part to open first
    open_now: frozenset[str]


def scene_model(env: Any, evaluate: Any) -> SceneModel:
    """The scene model from a LIBERO env (privileged) and the session's predicate evaluation."""
    opener: dict[str, str] = {}
    claimed = {j for site in env.object_sites_dict.values() for j in (getattr(site, "joints", None) or ())}
    for region, site in env.object_sites_dict.items():
        parent = env.fixtures_dict.get(getattr(site, "parent_name", None))
        if parent is None or not _opens(parent):  # a stove has a joint too, but nothing opens
            continue
        if getattr(site, "joints", None):
            opener[region] = region  # a drawer's region: Open(region) reads the drawer's own joint
        elif set(getattr(parent, "joints", None) or ()) - claimed:
            # a region of a fixture whose joint no region owns: behind the fixture's door (the microwave)
            opener[region] = site.parent_name
    parts = sorted(set(opener.values()))
    states = evaluate([f"(Open {p})" for p in parts]) if parts else []
    return SceneModel(objects=frozenset(env.objects_dict), opener=opener,
                      open_now=frozenset(p for p, s in zip(parts, states, strict=True) if s.satisfied))


def _opens(fixture: Any) -> bool:
    """Whether a fixture's own model defines an open state (LIBERO's ``default_open_ranges``)."""
    spec = (getattr(fixture, "object_properties", None) or {}).get("articulation") or {}
    return bool(spec.get("default_open_ranges"))


def goal_subtasks(goal: Sequence[Sequence[str]], scene: SceneModel) -> list[Subtask]:
    """Ordered subtasks that achieve ``goal`` (LIBERO's parsed form: [name, arg, ...] per predicate)."""
    steps = [Subtask(_SKILL[g[0].lower()], g[1], g[2] if len(g) > 2 else None) for g in goal]
    ordered: list[Subtask] = []
    pending = list(steps)
    while pending:
        for s in pending:
            if _ready(s, pending):
                break
        else:  # a cycle (never seen in LIBERO's goals): keep the goal's order
            s = pending[0]
        pending.remove(s)
        ordered.append(s)
    out: list[Subtask] = []
    opened: set[str] = set()
    for s in ordered:
        part = scene.opener.get(s.target or "") if s.skill == "pick_place_in" else None
        if part and part not in scene.open_now and part not in opened:
            out.append(Subtask("open", part))
            opened.add(part)
        out.append(s)
    return out


def _ready(s: Subtask, pending: Sequence[Subtask]) -> bool:
    """Whether nothing still pending must come before ``s``."""
    for other in pending:
        if other is s:
            continue
        # a placement onto an object waits for that object's own placement
        if s.target is not None and other.target is not None and other.obj == s.target:
            return False
        # a close waits for what goes into the part it closes
        if s.skill == "close" and other.skill == "pick_place_in" and other.target is not None \
                and _same_part(s.obj, other.target):
            return False
    return True


def _same_part(part: str, region: str) -> bool:
    """A Close's part and an In's region name the same container (the region, or its fixture)."""
    return region == part or region.startswith(part + "_")
