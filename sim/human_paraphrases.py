"""The hand-written paraphrases of every LIBERO and roboharness_lh instruction (``human_paraphrases.yaml``).

Written before, and independently of, the scripted agent's parser, each one names the task whose
instruction it rewords, its ``split`` (``dev`` may be read to improve the parser; ``test`` is reported
and never tuned on) and its ``level`` (1 wording, 2 a conversational frame too, 3 restructured). The
language perturbation draws from the ``test`` half (:func:`perturbed`); the language benchmark
(``roboharness bench language``) reports both halves.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import yaml

from core.errors import InvalidInput

PARAPHRASE_FILE = Path(__file__).with_name("human_paraphrases.yaml")
SPLITS = ("dev", "test")
LEVELS = (1, 2, 3)


@dataclass(frozen=True)
class Paraphrase:
    suite: str
    task: str
    original: str
    text: str
    split: str
    level: int


def _key(instruction: str) -> str:
    return " ".join(instruction.lower().strip().rstrip(".").split())


@cache
def load(path: Path = PARAPHRASE_FILE) -> tuple[Paraphrase, ...]:
    """Every entry of the file, in its order; an entry whose split or level is not one of the known ones
    is a field error naming the task and the entry (the file is refused whole, never read in part)."""
    out = []
    for group in yaml.safe_load(path.read_text()):
        for p in group["paraphrases"]:
            for name, allowed in (("split", SPLITS), ("level", LEVELS)):
                if p.get(name) not in allowed:
                    raise InvalidInput(f"paraphrase {p!r} of {group['task']}: {name} must be one of "
                                       f"{', '.join(map(str, allowed))}", field=name)
            out.append(Paraphrase(group["suite"], group["task"], group["original"], p["text"], p["split"],
                                  int(p["level"])))
    return tuple(out)


def paraphrases(split: str | None = None) -> list[Paraphrase]:
    """Every paraphrase of ``split`` (both halves when None), in the file's order."""
    if split is not None and split not in SPLITS:
        raise InvalidInput(f"split must be one of {', '.join(SPLITS)}; got {split!r}", field="split")
    return [p for p in load() if split is None or p.split == split]


def of_instruction(instruction: str, split: str = "test") -> list[Paraphrase]:
    """The paraphrases of ``split`` whose original is ``instruction`` (case and a final period ignored)."""
    key = _key(instruction)
    return [p for p in paraphrases(split) if _key(p.original) == key]


def perturbed(instruction: str, severity: float, seed: int) -> str | None:
    """A ``test`` paraphrase of ``instruction`` for a language perturbation of ``severity`` (0, 1]: one of
    those up to the level the severity reaches (1/3 → level 1, 2/3 → 2, 1 → 3; the least reworded one
    where none is that close), chosen by a generator seeded by (seed, severity, instruction). None when
    the file has no paraphrase of this instruction."""
    pool = of_instruction(instruction, "test")
    if not pool or severity <= 0:
        return None
    reach = min(3, max(1, int(-(-severity * 3 // 1))))  # ceil(3 * severity)
    near = [p for p in pool if p.level <= reach] or [min(pool, key=lambda p: p.level)]
    rng = random.Random(f"{seed}|{severity:.6f}|{_key(instruction)}")  # str seeds: hash-seed independent
    return rng.choice(near).text
