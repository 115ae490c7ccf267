"""The words the scripted agent understands, read from ``lexicon.yaml`` (one data file, next to this module).

Object categories are LIBERO's object class names (``akita_black_bowl``, ``flat_stove`` …): the scene
description names objects ``<category>_<n>``, so a category is what grounding matches against. This module
turns the file into the tables the parser and the grounder look words up in; it decides nothing itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import yaml

LEXICON_FILE = Path(__file__).with_name("lexicon.yaml")


@dataclass(frozen=True)
class Part:
    """A named region of a fixture, as its lexicon entry describes it."""
    suffix: str  # the region's name after the fixture's instance name ("top_region")
    noun: str  # drawer | shelf | compartment | top | burner | inside | side | slot
    level: str | None = None  # top / middle / bottom (drawers, shelves)
    side: str | None = None  # front / back / left / right (compartments)
    default: bool = False  # the one meant when no position is said

    @property
    def holds_inside(self) -> bool:
        """Whether a thing put there is *in* it (LIBERO's In) rather than *on* it (On)."""
        return self.noun in ("drawer", "shelf", "compartment", "inside", "slot")


@dataclass(frozen=True)
class Category:
    name: str
    nouns: tuple[str, ...]
    colours: frozenset[str] = frozenset()
    adjectives: frozenset[str] = frozenset()
    on: str | None = None  # region suffix that "on it" targets (None: the object itself)
    inside: str | None = None  # region suffix that "in it" targets (None: the object itself, or ambiguous)
    under: str | None = None
    door: bool = False
    nests: bool = False  # two of these put on one place are stacked (bowls, plates)
    switch: bool = False  # turned on and off (a stove's knob)
    parts: tuple[Part, ...] = field(default_factory=tuple)

    def part(self, suffix: str) -> Part | None:
        return next((p for p in self.parts if p.suffix == suffix), None)

    @property
    def openable(self) -> bool:
        return self.door or any(p.noun == "drawer" for p in self.parts)


@dataclass(frozen=True)
class Lexicon:
    categories: dict[str, Category]
    nouns: dict[str, tuple[str, ...]]  # noun phrase -> categories it names, in the order of their lists
    noun_rank: dict[tuple[str, str], int]  # (noun, category) -> position of the noun in that category's list
    part_nouns: dict[str, str]
    packaging: frozenset[str]
    plurals: dict[str, str]
    verbs: dict[str, str]  # verb phrase (base form) -> action class
    inflections: dict[str, str]
    particles: dict[str, frozenset[str]]
    prepositions: dict[str, str]  # phrase -> relation
    positions: dict[str, str]  # word -> position key
    sizes: dict[str, str]
    states: dict[str, str]
    ordinals: dict[str, int]
    numbers: dict[str, int]
    quantifiers: dict[str, int]
    fillers: frozenset[str]
    directional_particles: frozenset[str]
    frame_heads: tuple[tuple[str, ...], ...]  # longest first
    frame_tails: tuple[tuple[str, ...], ...]
    separators: tuple[tuple[str, ...], ...]
    after_words: frozenset[str]
    before_words: frozenset[str]
    colours: frozenset[str]
    adjectives: frozenset[str]

    def categories_of(self, noun: str) -> tuple[str, ...]:
        return self.nouns.get(noun, ())


def _words(phrases: list[str]) -> tuple[tuple[str, ...], ...]:
    return tuple(sorted((tuple(p.split()) for p in phrases), key=len, reverse=True))


def _check_words(data: Any, where: str = "lexicon") -> None:
    """Every word of the file is a string: YAML reads a bare on/off/yes/no as a boolean."""
    if isinstance(data, dict):
        for k, v in data.items():
            if not isinstance(k, str):
                raise ValueError(f"{where}: key {k!r} is not a word (quote it in {LEXICON_FILE.name})")
            if k not in ("door", "nests", "switch", "default"):
                _check_words(v, f"{where}/{k}")
    elif isinstance(data, list):
        for v in data:
            _check_words(v, where)
    elif not isinstance(data, (str, int)) or isinstance(data, bool):
        raise ValueError(f"{where}: {data!r} is not a word (quote it in {LEXICON_FILE.name})")


def build(data: dict[str, Any]) -> Lexicon:
    _check_words(data)
    cats: dict[str, Category] = {}
    nouns: dict[str, list[str]] = {}
    rank: dict[tuple[str, str], int] = {}
    for name, entry in data["categories"].items():
        parts = tuple(Part(suffix, p["part"], p.get("level"), p.get("side"), bool(p.get("default")))
                      for suffix, p in (entry.get("parts") or {}).items())
        cat = Category(name, tuple(entry["nouns"]), frozenset(entry.get("colours", ())),
                       frozenset(entry.get("adjectives", ())), entry.get("on"), entry.get("in"), entry.get("under"),
                       bool(entry.get("door")), bool(entry.get("nests")), bool(entry.get("switch")), parts)
        cats[name] = cat
        for i, n in enumerate(cat.nouns):
            nouns.setdefault(n, []).append(name)
            rank[(n, name)] = i
    verbs = {phrase: action for action, phrases in data["verbs"].items() for phrase in phrases}
    preps = {phrase: rel for rel, phrases in data["prepositions"].items() for phrase in phrases}
    positions = {w: key for key, words in data["positions"].items() for w in words}
    sizes = {w: key for key, words in data["sizes"].items() for w in words}
    states = {w: key for key, words in data["states"].items() for w in words}
    seq = data["sequence"]
    return Lexicon(
        categories=cats, nouns={k: tuple(v) for k, v in nouns.items()}, noun_rank=rank,
        part_nouns=dict(data["part_nouns"]), packaging=frozenset(data["packaging"]), plurals=dict(data["plurals"]),
        verbs=verbs, inflections=dict(data["inflections"]),
        particles={p: frozenset(v) for p, v in data["particles"].items()}, prepositions=preps,
        positions=positions, sizes=sizes, states=states, ordinals=dict(data["ordinals"]),
        numbers=dict(data["numbers"]), quantifiers=dict(data["quantifiers"]), fillers=frozenset(data["fillers"]),
        directional_particles=frozenset(data["directional_particles"]),
        frame_heads=_words(data["frames"]["head"]), frame_tails=_words(data["frames"]["tail"]),
        separators=_words(seq["separators"]), after_words=frozenset(seq["after"]),
        before_words=frozenset(seq["before"]),
        colours=frozenset(c for cat in cats.values() for c in cat.colours),
        adjectives=frozenset(a for cat in cats.values() for a in cat.adjectives))


@cache
def lexicon() -> Lexicon:
    """The agent's lexicon, read once from ``lexicon.yaml``."""
    return build(yaml.safe_load(LEXICON_FILE.read_text()))


def category(name: str) -> Category | None:
    return lexicon().categories.get(name)
