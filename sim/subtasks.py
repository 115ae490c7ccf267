"""Subtasks: the unit of work a policy is asked to do, and the goal predicate that verifies it.

A subtask is structured (skill + grounded object names) so that its success is checked with the
simulator's own BDDL predicates. The agent builds subtasks from the instruction and the scene
description; it never reads the task's BDDL goal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from core.errors import InvalidInput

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
