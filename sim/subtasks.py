"""Subtasks: the unit of work a policy is asked to do, and the goal predicate that verifies it.

A subtask is structured (skill + grounded object names) so that its success is checked with the
simulator's own BDDL predicates. The agent builds subtasks from the instruction and the scene
description; it never reads the task's BDDL goal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from core.errors import InvalidInput
from sim.types import SceneNames

Skill = Literal["pick_place_on", "pick_place_in", "open", "close", "turn_on", "turn_off"]
SKILLS: tuple[str, ...] = ("pick_place_on", "pick_place_in", "open", "close", "turn_on", "turn_off")
PICK_PLACE_SKILLS = ("pick_place_on", "pick_place_in")
ARTICULATED_SKILLS = ("open", "close", "turn_on", "turn_off")

_PREDICATE = {
    "pick_place_on": "On",
    "pick_place_in": "In",
    "open": "Open",
    "close": "Close",
    "turn_on": "TurnOn",
    "turn_off": "TurnOff",
}


@dataclass(frozen=True)
class Subtask:
    skill: str
    obj: str  # the object moved, or the articulated part (e.g. wooden_cabinet_1_top_region)
    target: str | None = None  # where it goes (object or region name), for pick-and-place
    instruction: str = ""  # natural-language form given to language-conditioned policies

    def __post_init__(self) -> None:
        if self.skill not in SKILLS:
            raise InvalidInput(f"unknown skill {self.skill!r}; one of {', '.join(SKILLS)}", field="skill")
        if not self.obj:
            raise InvalidInput("a subtask needs an object", field="obj")
        if self.skill in PICK_PLACE_SKILLS and not self.target:
            raise InvalidInput(f"skill {self.skill} needs a target", field="target")

    @property
    def predicate(self) -> str:
        """The BDDL predicate whose truth is this subtask's success."""
        name = _PREDICATE[self.skill]
        if self.target:
            return f"({name} {self.obj} {self.target})"
        return f"({name} {self.obj})"

    def to_dict(self) -> dict[str, str | None]:
        return {"skill": self.skill, "obj": self.obj, "target": self.target, "instruction": self.instruction}


def check_in_scene(subtask: Subtask, scene: SceneNames) -> None:
    """Refuse, before any policy acts, a subtask whose names are not of the kind its skill needs:
    pick-and-place moves a movable object onto an object, a fixture or a region (into a region); open,
    close and turn act on an articulated object or fixture, or a region of one. (A drawer region as
    the object to move, a misparse, once reached LIBERO's predicate code and came back as a KeyError.)
    The error names the field and lists the names of the kind it needed."""
    kind = scene.kind(subtask.obj)
    if subtask.skill in PICK_PLACE_SKILLS:
        if kind != "object":
            raise InvalidInput(f"{subtask.skill} moves a movable object of the scene; {subtask.obj!r} is "
                               f"{_what(kind)}. Movable objects: {', '.join(scene.objects) or 'none'}",
                               field="obj", details={"choices": list(scene.objects)})
        target = subtask.target or ""
        into = subtask.skill == "pick_place_in"
        places = [n for n in (insides(scene) if into else scene.all()) if n != subtask.obj]
        if target not in places:
            need = ("a region or something with an inside (a drawer, a basket)" if into
                    else "another object, a fixture or a region")
            said = "the object itself" if target == subtask.obj else _what(scene.kind(target))
            raise InvalidInput(f"{subtask.skill} puts {subtask.obj} {'into' if into else 'onto'} {need}; "
                               f"{target!r} is {said}", field="target", details={"choices": places})
        return
    parts = articulated_parts(scene)
    if subtask.obj not in parts:
        raise InvalidInput(f"{subtask.skill} acts on an articulated part (a drawer, a door, a knob); "
                           f"{subtask.obj!r} is {_what(kind)}. Articulated: {', '.join(parts) or 'none'}",
                           field="obj", details={"choices": parts})


def insides(scene: SceneNames) -> list[str]:
    """What something can be put into: the regions, and the objects and fixtures that own one."""
    owners = set(scene.regions.values())
    return [*scene.regions, *(n for n in (*scene.objects, *scene.fixtures) if n in owners)]


def articulated_parts(scene: SceneNames) -> list[str]:
    """The articulated objects and fixtures of a scene, and the regions that belong to one."""
    return [*(n for n in (*scene.objects, *scene.fixtures) if n in scene.articulated),
            *(r for r, parent in scene.regions.items() if parent in scene.articulated)]


def _what(kind: str | None) -> str:
    return {"object": "a movable object", "fixture": "a fixture", "region": "a region"}.get(kind or "",
                                                                                              "not in this scene")
