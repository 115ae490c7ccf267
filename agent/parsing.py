"""Instruction → ordered steps with unresolved referring expressions.

A small, deterministic semantic parser for manipulation instructions: clause splitting (commas,
"and", "then", "finally", "after …ing", "before …ing"), verb gapping ("place A on B, C on D"),
coordination ("the butter and the pudding"), pronouns ("it", "them"), reduced relatives ("the bowl on
the stove onto the plate": the last destination preposition is the goal, earlier ones describe the
object). Grounding the noun phrases to scene objects happens later (agent.grounding), on what the
scene-description tool returns.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

from agent import lexicon as lx


class ParseError(ValueError):
    """The instruction contains a clause the parser cannot read; the message names it."""


@dataclass(frozen=True)
class NounPhrase:
    text: str
    category: str | None = None  # LIBERO object category (None for pronouns)
    part: str | None = None  # drawer level ("top"), "door" …
    modifiers: tuple[str, ...] = ()
    plural: bool = False
    count: int | None = None  # 2 for "both", -1 for "all"
    pronoun: str | None = None  # "it" / "them"
    # (relation, phrase): "on"/"in"/"from" constraints from reduced relatives
    constraints: tuple[tuple[str, NounPhrase], ...] = ()
    state: str | None = None  # "open"/"closed" when said ("the open drawer")
    name: str | None = None  # already grounded to a scene object/region (set by the planner, not the parser)


@dataclass(frozen=True)
class Step:
    action: str  # place | open | close | turn_on | turn_off | swap | fetch
    obj: NounPhrase
    relation: str | None = (
        None  # "on" / "in" for place, or beside the destination: right_of, left_of, front_of, behind, next_to
    )
    dest: NounPhrase | None = None
    obj2: NounPhrase | None = None  # swap partner
    clause: str = ""


@dataclass
class _State:
    last_verb: str | None = None
    pending: list[NounPhrase] = field(default_factory=list)  # collected/fetched, awaiting a destination
    last_dest: NounPhrase | None = None  # where the last thing was put: what "close it" closes


_FILLER = re.compile(r"\b(please|carefully|then|finally|first|next|lastly|also|afterwards|now)\b\s*")
_RELATIVE = re.compile(r"\b(that is|which is|that's|that are|which are|currently|sitting|located|placed|lying)\s+")
_PARTICLE = re.compile(r"\b(turn|switch|power)\s+(the\s+[a-z ]+?)\s+(on|off)\b")


# Conversational framing around the command ("could you …?", "your task is to …", "… for me, please").
_FRAME_HEAD = re.compile(
    r"^(?:please|kindly|(?:could|can|would|will) you(?: please)?|i (?:need|want|would like|'d like) you to"
    r"|your (?:task|job|goal) is to|the (?:goal|task|objective)(?: is)?(?: to)?\s*:|(?:go ahead|proceed) and"
    r"|make sure (?:to|that you)|try to|let's)\s+")
_FRAME_TAIL = re.compile(r"\s*(?:,?\s*please|for me|,?\s*thanks|,?\s*thank you)$")
# Rewrites to the parser's canonical phrasing: possessive drawers, "the heat" of a stove, "the two the …",
# a state adjective said as a verb phrase ("the pull open drawer").
_REWRITES: tuple[tuple[re.Pattern[str], str], ...] = (
    (re.compile(r"\bthe ([a-z]+(?: [a-z]+)?)'s (top|middle|bottom) drawer\b"), r"the \2 drawer of the \1"),
    (re.compile(r"\b(turn|switch) the heat (on|off) (?:for|under|of)\b"), r"\1 \2"),
    (re.compile(r"\b(turn|switch) (on|off) the heat (?:for|under|of)\b"), r"\1 \2"),
    (re.compile(r"\bthe two the\b"), "both the"),
    (re.compile(r"\bthe (?:pull|pulled|slide|slid) open\b"), "the open"),
)


def _strip_frame(s: str) -> str:
    while True:
        t = _FRAME_TAIL.sub("", _FRAME_HEAD.sub("", s)).strip(" ,")
        if t == s:
            return s
        s = t


def normalize(instruction: str) -> str:
    s = instruction.strip().lower()
    s = re.sub(r"[.!?]+$", "", s)
    s = _strip_frame(s)
    s = s.replace(";", ",").replace(" , ", ", ")
    for pattern, repl in _REWRITES:
        s = pattern.sub(repl, s)
    s = _PARTICLE.sub(lambda m: f"{m.group(1)} {m.group(3)} {m.group(2)}", s)
    s = _RELATIVE.sub("", s)
    s = re.sub(r"\s+", " ", s)
    return s


def _starts_with_verb(text: str) -> str | None:
    t = _FILLER.sub("", text.strip()).strip()
    for verb in sorted(_ALL_VERBS, key=len, reverse=True):
        if t == verb or t.startswith(verb + " "):
            return verb
    return None


_ALL_VERBS = (lx.PLACE_VERBS + lx.FETCH_VERBS + lx.OPEN_VERBS + lx.CLOSE_VERBS + lx.ON_VERBS + lx.OFF_VERBS
              + lx.SWAP_VERBS)


def _verb_action(verb: str) -> str:
    if verb in lx.SWAP_VERBS:
        return "swap"
    if verb in lx.OPEN_VERBS:
        return "open"
    if verb in lx.CLOSE_VERBS:
        return "close"
    if verb in lx.ON_VERBS:
        return "turn_on"
    if verb in lx.OFF_VERBS:
        return "turn_off"
    if verb in lx.FETCH_VERBS:
        return "fetch"
    return "place"


def split_clauses(s: str) -> list[str]:
    """Top-level clauses in execution order ('after'/'before' gerund clauses reordered)."""
    s = re.sub(r"\b(after|before)\s+(\w+ing)\b", lambda m: f", {m.group(1)} {m.group(2)}", s)
    raw = [c.strip() for c in re.split(r",|\band then\b|\bthen\b|\bafter that\b", s) if c.strip()]
    pieces: list[str] = []
    for c in raw:
        c = re.sub(r"^(and|also)\s+", "", c).strip()
        # "put X in the drawer and close it": split on "and" followed by a verb
        parts = re.split(
            r"\band\s+(?=(?:" + "|".join(re.escape(v) for v in sorted(_ALL_VERBS, key=len, reverse=True)) + r")\b)", c
        )
        pieces += [p.strip() for p in parts if p.strip()]
    ordered: list[str] = []
    for p in pieces:
        m = re.match(r"^(after|before)\s+(\w+ing)\b(.*)$", p)
        if m:
            verb = lx.GERUNDS.get(m.group(2), m.group(2)[:-3])
            clause = (verb + m.group(3)).strip()
            if m.group(1) == "after" and ordered:
                ordered.insert(len(ordered) - 1, clause)  # it happens before the clause it follows
            else:
                ordered.append(clause)
        else:
            ordered.append(p)
    return ordered


def _find_head(words: list[str]) -> tuple[int, int, str, bool] | None:
    """(start, end, category, plural) of the head noun: the longest lexicon match, last one wins ties."""
    best = None
    for i in range(len(words)):
        for j in range(min(len(words), i + 4), i, -1):
            phrase = " ".join(words[i:j])
            plural = False
            if phrase in lx.PLURALS:
                phrase, plural = lx.PLURALS[phrase], True
            elif phrase not in lx.NOUNS and words[j - 1] in lx.PLURALS:  # "moka pots" → "moka pot"
                singular = " ".join(words[i:j - 1] + [lx.PLURALS[words[j - 1]]])
                if singular in lx.NOUNS:
                    phrase, plural = singular, True
            if phrase in lx.NOUNS or phrase in ("drawer", "drawers", "door"):
                cat = lx.NOUNS.get(phrase, "wooden_cabinet" if phrase.startswith("drawer") else "door")
                if phrase == "drawers":
                    plural = True
                return (i, j, cat, plural) if best is None else best
    return best


def parse_np(text: str) -> NounPhrase:
    t = text.strip()
    t = re.sub(r"^(of|to)\s+", "", t)
    if t in ("it", "this", "that"):
        return NounPhrase(text=t, pronoun="it")
    if t in ("them", "they", "these", "those", "all of them", "them all"):
        return NounPhrase(text=t, pronoun="them", plural=True)
    # post-modifiers: first preposition after the head noun starts a constraint
    words = t.split()
    head = _find_head(words)
    if head is None:
        raise ParseError(f"no known object in {text!r}")
    category: str | None
    i, j, category, plural = head
    pre = words[:i]
    post = words[j:]
    count = None
    mods: list[str] = []
    state = None
    part = None
    for w_i, w in enumerate(pre):
        if w in ("the", "a", "an", "of"):
            continue
        if w in lx.QUANTIFIERS:
            count = lx.QUANTIFIERS[w]
            plural = True
        elif w in ("open", "opened"):
            state = "open"
        elif w == "closed":
            state = "closed"
        elif w in lx.DRAWER_LEVELS and words[j - 1].startswith("drawer"):
            part = w
        elif w in lx.MODIFIERS:
            mods.append("middle" if w in ("center", "centre") else w)
        elif w == "already":
            continue
        elif w_i == len(pre) - 1 and w.isalpha():
            mods.append(w)  # an unknown adjective: kept, grounding may ignore it
    if category == "door":
        category, part = None, "door"
    constraints: list[tuple[str, NounPhrase]] = []
    if post:
        rest = " ".join(post)
        m = re.match(r"^of (?:the )?(.+)$", rest)
        if m and part is not None:
            owner = parse_np(m.group(1))
            if part == "door" and owner.category:
                category = owner.category
            rest = ""
        while rest:
            m = re.match(r"^(on top of|on|onto|in|inside|into|from|at|near|next to|beside)\s+(.+)$", rest)
            if not m:
                break
            rel = {"on top of": "on", "onto": "on", "inside": "in", "into": "in"}.get(m.group(1), m.group(1))
            constraints.append((rel, parse_np(m.group(2))))
            rest = ""
    if part is None and words[j - 1].startswith("drawer"):
        part = "drawer"
    if "remaining" in mods or "other" in mods:
        plural = plural or words[j - 1].endswith("s")
    return NounPhrase(text=t, category=category, part=part, modifiers=tuple(mods), plural=plural, count=count,
                      constraints=tuple(constraints), state=state)


def _split_objects(text: str) -> list[str]:
    parts = [p.strip() for p in re.split(r",|\band\b|\bas well as\b", text) if p.strip()]
    out: list[str] = []
    carry = ""  # a headless first conjunct: "the yellow and white mug" is one mug
    for p in parts:
        if _find_head(p.split()) is None:
            if out and not carry:
                out[-1] += " " + p  # "macaroni and cheese" style: not an object on its own
            else:
                carry = f"{carry} and {p}" if carry else p
            continue
        out.append(f"{carry} and {p}" if carry else p)
        carry = ""
    if carry:
        out.append(carry)  # nothing to attach it to: parse_np will name it in its error
    if len(out) > 1:
        # "both the alphabet soup and the tomato sauce": the quantifier counts the conjuncts, not soups
        out[0] = re.sub(r"^(both|all)\s+(of\s+)?", "", out[0])
    return out


_DEST_PREPS = sorted((*lx.IN_PREPS, *lx.ON_PREPS, *lx.SPATIAL_PREPS), key=len, reverse=True)  # longest first
_DEST_PATTERN = re.compile(r"\b(" + "|".join(re.escape(p) for p in _DEST_PREPS) + r")\b")


def _split_destination(rest: str) -> tuple[str, str | None, str | None]:
    """'X on the stove onto the plate' → ('X on the stove', 'on', 'the plate'): the last preposition.
    A placement beside something ('to the right of the plate') is one preposition, its relation 'right_of'."""
    for m in reversed(list(_DEST_PATTERN.finditer(rest))):
        obj_text, dest_text = rest[: m.start()].strip(), rest[m.end():].strip()
        if not obj_text or not dest_text:
            continue
        if dest_text in ("it", "them") or _find_head(dest_text.split()):
            prep = m.group(1)
            relation = lx.SPATIAL_PREPS.get(prep) or ("in" if prep in lx.IN_PREPS else "on")
            return obj_text, relation, dest_text
    return rest, None, None


def parse(instruction: str) -> list[Step]:
    """The ordered steps of an instruction. Raises ParseError naming a clause it cannot read."""
    s = normalize(instruction)
    steps: list[Step] = []
    st = _State()
    last_obj: list[NounPhrase] = []
    for clause in split_clauses(s):
        body = _FILLER.sub("", clause).strip()
        verb = _starts_with_verb(body)
        if verb is not None:
            rest = body[len(verb):].strip()
            st.last_verb = verb
        elif st.last_verb is not None:
            verb, rest = st.last_verb, body  # gapping: "…, the center bowl on the plate"
        else:
            raise ParseError(f"no action verb in clause {clause!r}")
        action = _verb_action(verb)
        if action == "swap":
            a, b = (_split_objects(re.sub(r"^(the )?(positions?|places?) of ", "", rest)) + [None, None])[:2]
            if a is None or b is None:
                raise ParseError(f"swap needs two objects in {clause!r}")
            steps.append(Step("swap", parse_np(a), obj2=parse_np(b), clause=clause))
            last_obj = [steps[-1].obj, steps[-1].obj2]  # type: ignore[list-item]
            continue
        if action in ("open", "close", "turn_on", "turn_off"):
            # "put the mug in the microwave and close it": what one opens or closes is the container, not the mug
            np_ = _resolve_pronoun(parse_np(rest), [st.last_dest] if st.last_dest is not None else last_obj)
            steps.append(Step(action, np_, clause=clause))
            last_obj = [np_]
            continue
        # "open the drawer and put the bowl inside": a bare final preposition points back at the last thing named
        rest = re.sub(r"\b(inside|into|in|onto|on top)$", lambda m: f"{m.group(1)} it", rest) if last_obj else rest
        obj_text, relation, dest_text = _split_destination(rest)
        if action == "fetch" and relation is None:
            # "retrieve the bowl from the drawer": source is a constraint on the object
            m = re.match(r"^(.+?)\s+from\s+(.+)$", obj_text)
            objs = [parse_np(o) for o in _split_objects(m.group(1) if m else obj_text)]
            if m:
                src = parse_np(m.group(2))
                objs = [replace(o, constraints=o.constraints + (("in", src),)) for o in objs]
            st.pending += objs
            last_obj = objs
            continue
        if relation is None:
            if verb in lx.FETCH_VERBS or (st.pending and verb not in lx.PLACE_VERBS):
                st.pending += [parse_np(o) for o in _split_objects(obj_text)]
                continue
            raise ParseError(f"no destination in clause {clause!r}")
        assert dest_text is not None
        dest = _resolve_pronoun(parse_np(dest_text), last_obj)
        if obj_text in ("it", "them", "they", "these", "those") or not obj_text:
            objs = st.pending or last_obj
            if not objs:
                raise ParseError(f"{obj_text!r} refers to nothing in {clause!r}")
            if obj_text == "it":
                objs = objs[-1:]
        else:
            objs = [parse_np(o) for o in _split_objects(obj_text)]
            objs = [_resolve_pronoun(o, last_obj) for o in objs]
            if st.pending and verb in lx.FETCH_VERBS:
                objs = st.pending + objs
        st.pending = []
        for o in objs:
            steps.append(Step("place", o, relation=relation, dest=dest, clause=clause))
        st.last_dest = dest
        last_obj = [dest] if dest.part is not None else objs
    if not steps and not st.pending:
        raise ParseError(f"no steps in instruction {instruction!r}")
    if st.pending:
        raise ParseError(f"no destination given for {', '.join(p.text for p in st.pending)}")
    # cataphora from a reordered "after …ing" clause: "turn on the stove after putting the pan on it"
    for k, step in enumerate(steps):
        if step.dest is not None and step.dest.pronoun and k + 1 < len(steps):
            steps[k] = replace(step, dest=steps[k + 1].obj)
    for step in steps:
        if step.obj.pronoun or (step.dest is not None and step.dest.pronoun):
            unresolved = step.obj if step.obj.pronoun else step.dest
            raise ParseError(f"cannot tell what {unresolved.text if unresolved else ''!r} "
                             f"refers to in {step.clause!r}")
    return steps


def _resolve_pronoun(np_: NounPhrase, last: list[NounPhrase]) -> NounPhrase:
    if np_.pronoun and last:
        return last[-1] if np_.pronoun == "it" else replace(last[-1], plural=True)
    return np_
