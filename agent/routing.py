"""Routing: which policy gets a subtask, from cards, execution statistics and understanding checks.

Pure functions over the evidence the agent gathered through tools, so the rule is testable and its
reasons are printed into the trace.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from agent.vocabulary import PLANNER


@dataclass
class PolicyInfo:
    name: str
    type: str
    skills: tuple[str, ...]
    objects: tuple[str, ...] = ()  # known object categories, empty = not restricted by the card
    uses_images: bool = False
    uses_poses: bool = True
    observed_failures: tuple[str, ...] = ()  # "skill objects=name" boundaries written by metadata evolution
    starts_anywhere: bool = False  # the card assumes no start state (a planner): a handoff needs no bridge
    # the card says it refuses before moving what it cannot model: a try outside its objects costs no step
    # and leaves the scene as it was, where a learned policy's failed try can disturb it (push a drawer shut)
    refuses_first: bool = False
    # the card's benchmark rows: (scene, skill, object kind, target kind) -> (successes, failures)
    measured: dict[tuple[str, str, str, str | None], tuple[int, int]] = field(default_factory=dict)
    packs: tuple[str, ...] = ()  # target types the card says it fills with several objects side by side


@dataclass
class Evidence:
    """What the agent knows when routing one subtask (all from tool results)."""

    skill: str
    obj_category: str
    obj: str = ""  # the subtask's object itself (a drawer region, a fixture): matched against card parts
    objects: str = ""  # the subtask's object and target as memory keys a rollout: sorted, comma-joined
    stats: dict[str, tuple[int, int]] = field(default_factory=dict)  # policy -> (successes, failures)
    scene_stats: dict[str, tuple[int, int]] = field(default_factory=dict)  # the same, in this scene only
    # the same, for this very subtask (its object and target) in this scene: the most specific evidence
    subtask_stats: dict[str, tuple[int, int]] = field(default_factory=dict)
    card_subtask_stats: dict[str, tuple[int, int]] = field(default_factory=dict)  # the cards' benchmark rows for it
    unmeasured: set[str] = field(default_factory=set)  # learned policies whose cards have benchmark rows, none for it
    semantic: dict[str, float] = field(default_factory=dict)  # policy -> similarity in [0, 1]
    visual: dict[str, float] = field(default_factory=dict)
    input_quality_ok: bool = True
    pose_uncertainty_ok: bool = True
    excluded: dict[str, str] = field(default_factory=dict)  # policy -> why (failed, out of competence)
    rules: list[dict[str, Any]] = field(default_factory=list)  # harness routing rules (evolution)
    target_category: str = ""  # the target's kind as cards name it (row_kind: flat_stove_cook_region)
    shared_target: int = 1  # how many of the plan's subtasks put an object on / in this subtask's target


@dataclass(frozen=True)
class Choice:
    policy: str
    score: float
    reasons: tuple[str, ...]
    ranking: tuple[tuple[str, float], ...]


_LEVELED_PART = re.compile(r"^(?P<owner>.+?)_\d+_(?P<level>top|middle|bottom)_region$")
_NUMBERED = re.compile(r"^(?P<kind>.+)_(?P<n>\d+)(?P<part>(?:_[a-z]+)*)$")


def row_kind(name: str) -> str:
    """The kind a card's benchmark row names for an instance or its part (the card's own rule, read
    from its field description): the instance number dropped, 'wooden_cabinet_1_top_region' ->
    'wooden_cabinet_top_region', 'akita_black_bowl_2' -> 'akita_black_bowl'."""
    m = _NUMBERED.match(name)
    return m["kind"] + m["part"] if m else name
_ONLY = re.compile(r"\((?P<verb>\w+) only\)")
_VERB_SKILL = {"opening": "open", "closing": "close", "turning on": "turn_on", "turning off": "turn_off"}


def lists_object(objects: tuple[str, ...], name: str, skill: str) -> bool:
    """Whether a card's ``objects`` list covers ``name`` for ``skill``. An entry is an object category
    (``akita_black_bowl``) or a fixture category with the parts it covers (``wooden_cabinet top and middle
    drawers``, ``flat_stove knob``, ``microwave door (closing only)``): a drawer region is covered when
    its fixture's entry names its level, a fixture when an entry starts with its category and any
    "(… only)" admits the skill."""
    head, _, tail = name.rpartition("_")
    category = head if tail.isdigit() else name
    if category in objects:
        return True
    m = _LEVELED_PART.match(name)
    owner, level = (m["owner"], m["level"]) if m else (category, None)
    for entry in objects:
        first, _, rest = entry.partition(" ")
        if first != owner or not rest:
            continue
        if level is not None and level not in rest.replace(",", " ").split():
            continue
        only = _ONLY.search(rest)
        if only and _VERB_SKILL.get(only["verb"]) not in (None, skill):
            continue
        return True
    return False


def policy_info_from_card(card: dict[str, Any]) -> PolicyInfo:
    """From get_policy_card's result (or a card's front matter alone, which carries its type too)."""
    fm = card.get("front_matter", card)
    kind = str(card.get("type", fm.get("type", "")))
    caps = fm.get("capabilities", {}) or {}
    interface = fm.get("interface", {}) or {}
    keys = [str(k) for k in (interface.get("observation_keys") or [])]
    observed: list[str] = []
    for c in fm.get("constraints", []) or []:
        if isinstance(c, str) and c.startswith("observed: fails on "):
            # "observed: fails on SKILL col=value, col=value": entries part at ", "; an objects value is the
            # memory's key of a rollout's object and target, itself comma-joined without a space
            skill, _, where = c[len("observed: fails on "):].partition(" ")
            observed += [f"{skill} {w.strip()}" for w in where.split(", ") if w.strip()]
    assumptions = [str(a).lower() for a in fm.get("assumptions", []) or []]
    measured = {(str(r["scene"]), str(r["skill"]), str(r["object"]), r.get("target")):
                (int(r["successes"]), int(r["attempts"]) - int(r["successes"]))
                for r in (fm.get("historical_statistics", {}) or {}).get("per_subtask", []) or []}
    return PolicyInfo(
        measured=measured,
        name=fm["name"],
        starts_anywhere=any(a.startswith("starts from any") for a in assumptions),
        refuses_first=any(a.startswith("refuses before moving") for a in assumptions),
        observed_failures=tuple(dict.fromkeys(observed)),  # each boundary once, in the card's order
        type=kind,
        skills=tuple(caps.get("skills", []) or fm.get("skills", []) or ()),
        objects=tuple(caps.get("objects", []) or ()),
        packs=tuple(caps.get("packs", []) or ()),
        uses_images=any("image" in k or "rgb" in k for k in keys),
        uses_poses=any("pose" in k or "perception" in k for k in keys) or kind == PLANNER,
    )


# What an object outside a policy's card costs its score: a policy that would act on it may fail and
# disturb the scene (0.5); one that refuses before moving loses only the time of asking.
REFUSAL_COST = 0.1
# A target the plan fills with several objects (butter and pudding in the pan): a policy whose card says it
# sets them side by side gains this, one that sets each where its data put it (the centre) loses it — the
# first object set there leaves no room for the next, however well it does each one alone.
PACK_WEIGHT = 2.0
PROBE_MARGIN = 0.5  # the weight of one "not among its measured subtasks"


def beta_mean(s: int, f: int) -> float:
    return (1 + s) / (2 + s + f)


def route(policies: list[PolicyInfo], ev: Evidence, *, use_understanding: bool = True) -> Choice:
    """Score every admissible policy; highest wins, ties by name. Raises LookupError when none is left."""
    ranking: list[tuple[str, float, list[str]]] = []
    # a target the plan fills with several objects, and some policy still in the running packs it
    packed = ev.shared_target > 1 and any(ev.target_category in q.packs for q in policies if q.name not in ev.excluded)
    for p in sorted(policies, key=lambda p: p.name):
        if p.name in ev.excluded:
            continue
        reasons: list[str] = []
        if p.skills and ev.skill not in p.skills:
            continue
        score = 1.0
        reasons.append(f"card lists skill {ev.skill}")
        if p.objects:
            if lists_object(p.objects, ev.obj or ev.obj_category, ev.skill):
                score += 0.3
                reasons.append(f"card lists object {ev.obj_category}")
            elif p.refuses_first:
                score -= REFUSAL_COST
                reasons.append(f"{ev.obj_category} not among the card's objects (it refuses before moving: "
                               "asking costs no step)")
            else:
                score -= 0.5
                reasons.append(f"{ev.obj_category} not among the card's objects")
        if packed:
            if ev.target_category in p.packs:
                score += PACK_WEIGHT
                reasons.append(f"card: sets several objects side by side in {ev.target_category} "
                               f"(the plan puts {ev.shared_target} there)")
            else:
                score -= PACK_WEIGHT
                reasons.append(f"the plan puts {ev.shared_target} objects in {ev.target_category}; its card does "
                               "not say it sets them side by side (one set in the middle leaves no room)")
        if p.name in ev.unmeasured:
            score -= 0.5
            reasons.append("not among the subtasks its card's benchmark measured (its training tasks)")
        for boundary in p.observed_failures:
            skill, _, where = boundary.partition(" ")
            col, _, value = where.partition("=")
            # a boundary names the instances of one kind of subtask (this object onto that target); a
            # single name stands for its category (cards written before the target was part of the key)
            same = value == ev.objects if "," in value else value.rsplit("_", 1)[0] == ev.obj_category
            if skill == ev.skill and col == "objects" and same:
                score -= 0.8
                reasons.append(f"card: observed to fail on {value}")
                break
        # execution records, coarse to specific: (table, weight, how the reason names it)
        for table, weight, where in ((ev.stats, 1.5, "history"), (ev.scene_stats, 2.0, "in this scene"),
                                     (ev.subtask_stats, 2.0, "on this very subtask here"),
                                     (ev.card_subtask_stats, 2.0, "card: measured on this subtask")):
            s, f = table.get(p.name, (0, 0))
            if s + f:
                m = beta_mean(s, f)
                score += weight * (m - 0.5)
                reasons.append(f"{where} {s}/{s + f} successes (posterior mean {m:.2f})")
        if use_understanding:
            if p.name in ev.semantic:
                score += 0.5 * ev.semantic[p.name]
                reasons.append(f"semantic similarity {ev.semantic[p.name]:.2f}")
            if p.name in ev.visual:
                score += 0.3 * ev.visual[p.name]
                reasons.append(f"visual similarity {ev.visual[p.name]:.2f}")
            if not ev.input_quality_ok and p.uses_images and not p.uses_poses:
                score -= 0.6
                reasons.append("image quality low and the policy acts from images")
            if not ev.pose_uncertainty_ok and p.uses_poses and not p.uses_images:
                score -= 0.6
                reasons.append("pose estimates unstable and the policy plans from poses")
        for rule in ev.rules:
            if _rule_applies(rule, ev):
                if rule.get("prefer") == p.name:
                    score += float(rule.get("weight", 1.0))
                    reasons.append(f"rule {rule.get('id', '?')}: prefer {p.name}")
                if rule.get("avoid") == p.name:
                    score -= float(rule.get("weight", 1.0))
                    reasons.append(f"rule {rule.get('id', '?')}: avoid {p.name}")
        ranking.append((p.name, score, reasons))
    if not ranking:
        why = "; ".join(f"{k}: {v}" for k, v in ev.excluded.items()) or "no card lists this skill"
        raise LookupError(f"no policy left for {ev.skill} {ev.obj_category} ({why})")
    ranking.sort(key=lambda r: (-r[1], r[0]))
    best = _probe_first(ranking, {p.name: p for p in policies}, ev)
    return Choice(best[0], best[1], tuple(best[2]), tuple((n, round(s, 3)) for n, s, _ in ranking))


def _probe_first(ranking: list[tuple[str, float, list[str]]], infos: dict[str, PolicyInfo],
                 ev: Evidence) -> tuple[str, float, list[str]]:
    """The top of the ranking, unless nothing measured says it does this very subtask (none of its card's
    rows is this subtask, or those rows and this scene's history say it mostly fails) while a policy that
    refuses before moving scores within PROBE_MARGIN of it: that one is asked first. Its refusal costs no
    step and leaves the scene as it was; a failed try of a policy that acts can leave it disturbed."""
    top = ranking[0]
    here = ev.subtask_stats.get(top[0]) or ev.card_subtask_stats.get(top[0])
    if top[0] not in ev.unmeasured and (here is None or beta_mean(*here) >= 0.5):
        return top
    for name, score, reasons in ranking[1:]:
        if infos[name].refuses_first and score >= top[1] - PROBE_MARGIN:
            why = (f"asked before {top[0]} ({top[1]:.2f}), which nothing measured shows doing this subtask: "
                   "it refuses before moving, so a refusal costs no step")
            return name, score, [why, *reasons]
    return top


def _rule_applies(rule: dict[str, Any], ev: Evidence) -> bool:
    when = rule.get("when", {}) or {}
    if "skill" in when and when["skill"] != ev.skill:
        return False
    if "object" in when and when["object"] != ev.obj_category:
        return False
    if "input_quality_ok" in when and bool(when["input_quality_ok"]) != ev.input_quality_ok:
        return False
    return True
