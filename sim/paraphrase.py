"""Rule-based paraphrases of LIBERO instructions, for the ``language`` perturbation.

LIBERO-Plus perturbs the instruction with synonyms, reordering and added conversational framing;
here the same three kinds of change come from a fixed table, so that a paraphrase is a pure
function of (instruction, severity, seed) and a run can be repeated exactly.
"""

from __future__ import annotations

import random
import re

# Phrase -> alternatives that keep the meaning (longest phrases first when applied).
SYNONYMS: dict[str, tuple[str, ...]] = {
    "pick up": ("grab", "lift up", "take"),
    "put": ("place", "set", "move"),
    "place": ("put", "set"),
    "turn on": ("switch on", "turn the heat on for"),
    "turn off": ("switch off",),
    "open": ("pull open", "slide open"),
    "close": ("shut", "push closed"),
    "on top of": ("onto", "on"),
    "into": ("inside", "in"),
    "cabinet": ("cupboard",),
    "stove": ("cooktop", "burner"),
    "wine bottle": ("bottle of wine",),
    "basket": ("bin",),
    "tray": ("serving tray",),
    "both": ("the two",),
}

TEMPLATES: tuple[str, ...] = (
    "please {x}",
    "could you {x}?",
    "{x}, please",
    "I need you to {x}",
    "your task is to {x}",
    "go ahead and {x}",
    "the goal: {x}",
    "can you {x} for me?",
)

_OF_THE = re.compile(r"\bthe (\w+) drawer of the (cabinet|cupboard)\b")
_AND = re.compile(r"^(.+?) and (put|place|pick|open|close|turn|push|stack|move|set|grab)\b(.*)$")


def _apply_synonyms(text: str, rng: random.Random, prob: float) -> str:
    out = text
    for phrase in sorted(SYNONYMS, key=len, reverse=True):
        pattern = re.compile(rf"\b{re.escape(phrase)}\b")
        if pattern.search(out) and rng.random() < prob:
            # Upper-case marker keeps a replaced phrase from being replaced again by a shorter rule.
            choice = rng.choice(SYNONYMS[phrase])
            out = pattern.sub("\x00" + choice.upper() + "\x01", out)
    return re.sub("\x00(.*?)\x01", lambda m: m.group(1).lower(), out)


def _restructure(text: str) -> str:
    text = _OF_THE.sub(lambda m: f"the {m.group(2)}'s {m.group(1)} drawer", text)
    m = _AND.match(text)
    if m:
        text = f"first {m.group(1)}, then {m.group(2)}{m.group(3)}"
    return text


def paraphrase(instruction: str, severity: float, seed: int) -> str:
    """A paraphrase whose distance from the original grows with severity (0 returns it unchanged).

    Up to severity 1/3 only synonyms change; up to 2/3 a conversational frame is added; above,
    the sentence is also restructured (possessives, "first …, then …").
    """
    if severity <= 0:
        return instruction
    rng = random.Random(f"{seed}|{severity:.6f}|{instruction}")  # str seeds are hash-seed independent
    text = instruction.strip().rstrip(".").lower()
    text = _apply_synonyms(text, rng, prob=min(1.0, 0.4 + severity))
    if severity > 2 / 3:
        text = _restructure(text)
    if severity > 1 / 3 or text == instruction.strip().lower():
        text = rng.choice(TEMPLATES).format(x=text)
    return text
