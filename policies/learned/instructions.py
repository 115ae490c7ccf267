"""Instruction wording for the demonstrations: a few templates per skill, so that the policy learns the
skill from what an instruction says rather than from one exact string.

The templates are deliberately *not* the language-perturbation table (sim/paraphrase.py): wording
from that table stays unseen in training, so a language-perturbed evaluation measures real transfer.
"""

from __future__ import annotations

import re

from sim.subtasks import Subtask

_NICE = {
    "akita_black_bowl": "black bowl",
    "flat_stove": "stove",
    "wooden_cabinet": "cabinet",
    "wine_bottle": "wine bottle",
    "cream_cheese": "cream cheese",
    "plate": "plate",
    "microwave": "microwave",
    # roboharness_lh objects, named as people (and the scripted agent) name them
    "chefmate": "frying pan",  # chefmate_8_frypan: the name pattern keeps only "chefmate"
    "glazed_rim_porcelain_ramekin": "ramekin",
    "wooden_tray": "tray",
    "white_bowl": "white bowl",
}
_LEVELS = ("top", "middle", "bottom")

TEMPLATES: dict[str, tuple[str, ...]] = {
    "open_drawer": ("open the {level} drawer of the cabinet", "open the {level} drawer",
                    "pull the {level} drawer of the cabinet open"),
    "close_drawer": ("close the {level} drawer of the cabinet", "close the {level} drawer",
                     "push the {level} drawer of the cabinet closed"),
    "open": ("open the {obj}", "open the door of the {obj}", "pull the {obj} door open"),
    "close": ("close the {obj}", "close the door of the {obj}", "push the {obj} door closed"),
    "turn_on": ("turn on the {obj}", "turn the {obj} on", "start the {obj}"),
    "turn_off": ("turn off the {obj}", "turn the {obj} off", "stop the {obj}"),
    "pick_place_on": ("put the {obj} on the {target}", "place the {obj} on top of the {target}",
                      "pick up the {obj} and put it on the {target}"),
    "pick_place_in": ("put the {obj} in the {target}", "place the {obj} into the {target}",
                      "pick up the {obj} and put it in the {target}"),
}


def nice_name(name: str) -> str:
    """'akita_black_bowl_1' -> 'black bowl'; 'wooden_cabinet_1_top_region' -> 'top drawer';
    'wooden_cabinet_1_top_side' -> 'top of the cabinet' (its lid, not its top drawer)."""
    if name.endswith("_top_side"):
        return f"top of the {nice_name(name.removesuffix('_top_side'))}"
    for level in _LEVELS:
        if f"_{level}_" in f"_{name}_" and "cabinet" in name:
            return f"{level} drawer"
    base = re.sub(r"_\d+(_.*)?$", "", name)
    return _NICE.get(base, base.replace("_", " "))


def template_key(subtask: Subtask) -> str:
    if subtask.skill in ("open", "close") and _drawer_level(subtask.obj):
        return f"{subtask.skill}_drawer"
    return subtask.skill


def _drawer_level(name: str) -> str | None:
    if "cabinet" not in name:
        return None
    for level in _LEVELS:
        if f"_{level}_" in f"_{name}_":
            return level
    return None


def instructions_for(subtask: Subtask) -> list[str]:
    """Every templated wording of a subtask (the first is the canonical one)."""
    level = _drawer_level(subtask.obj) or ""
    fill = {"level": level, "obj": nice_name(subtask.obj),
            "target": nice_name(subtask.target) if subtask.target else ""}
    return [t.format(**fill) for t in TEMPLATES[template_key(subtask)]]


def instruction_of(subtask: Subtask) -> str:
    """The subtask's own instruction, or the canonical wording when it carries none."""
    return subtask.instruction.strip() or instructions_for(subtask)[0]


def place_phrase(name: str) -> str:
    """A region or part in words, from its name's structure (bc_libero's subtask wordings):
    'desk_caddy_1_back_contain_region' -> 'back compartment of the desk caddy', 'basket_1_contain_region'
    -> 'basket', 'flat_stove_1_cook_region' -> 'stove', 'wooden_two_layer_shelf_1_top_side' -> 'top of
    the wooden two layer shelf'; cabinet parts and objects as :func:`nice_name` says them."""
    m = re.match(r"^(.*?_\d+)_(.+?)(?:_region)?$", name) if name.endswith(("_region", "_side")) else None
    if m is None or "cabinet" in name and not name.endswith("_side") and _drawer_level(name):
        return nice_name(name)
    owner = nice_name(m.group(1))
    words = [w for w in m.group(2).split("_") if w not in ("cook", "heating", "init")]
    if words == ["contain"] or not words:
        return owner
    if words[-1] == "contain":
        words[-1] = "compartment"
    elif words[-1] == "side":
        words = words[:-1]
    return f"{' '.join(words)} of the {owner}"


def subtask_wordings(subtask: Subtask) -> list[str]:
    """The templated wordings of a subtask with its parts and regions said in full (place_phrase), so
    that a caddy's compartment or a shelf's level is in the words; the first is the canonical one."""
    level = _drawer_level(subtask.obj) or ""
    fill = {"level": level, "obj": place_phrase(subtask.obj),
            "target": place_phrase(subtask.target) if subtask.target else ""}
    return [t.format(**fill) for t in TEMPLATES[template_key(subtask)]]
