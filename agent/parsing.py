"""Instruction → ordered steps whose noun phrases are still to be grounded in the scene.

A small grammar of manipulation commands over the words of ``lexicon.yaml``:

* **sentence**: clauses joined by commas, semicolons, "and", "then", "after that", "finally" …; a clause
  is an imperative (``VERB [particle] ARGS``: "pick the cream cheese up", "turn the stove on"), a
  declarative ("the bowl goes on the plate", "the tomato sauce should be put in the basket"), a wish ("I'd
  like the wine bottle placed on the cabinet", "I need the top drawer opened") or a subordinate clause
  ("after turning on the stove", "before putting …", "once you have opened …"), which is done before (or
  after) the clause it leans on. Conversational frames ("could you …", "… for me, please") are stripped.
* **arguments**: conjuncts ``NP [destination]`` joined by commas and "and": "the butter and the pudding in
  the pan" share the destination, "the side bowl on the cabinet, the center bowl on the plate" each have
  their own and reuse the verb. The destination of a placing verb is its last spatial phrase whose
  object is a noun phrase (on, in, on top of, under, next to, between A and B, in front of, behind, to the
  left/right of, "to"); earlier spatial phrases describe the object ("the bowl on the stove onto the
  plate"). After a verb of taking ("pick up", "take", "retrieve") every spatial phrase describes the
  object unless it is directional ("get the butter into the basket"); its destination comes later ("…
  and place it on the plate").
* **noun phrases**: quantifiers and numbers (both, all, each, two), determiners, pre-nominal words
  (colour, material, position, size, state, "remaining"/"other"), the head noun (or a part: drawer,
  shelf, compartment, door, top; "the cabinet's top drawer", "the top drawer of the cabinet", "the
  cabinet shelf"), packaging ("the can of soup", "the ketchup bottle") and post-nominal descriptions
  ("at the back", "on the left", "in the middle", "from table center", "on/in/from Y", "next to Y",
  "between A and B", "that is on Y"). Pronouns ("it", "them", "both of them") and "one" ("the right one")
  take the nearest fitting antecedent: what one opens is openable, what one turns on switches.

Nothing is guessed: a word the lexicon does not know, or a clause without an action, raises a
:class:`ParseError` that names the word and the clause. Grounding the phrases to scene objects comes later
(agent.grounding), on what the scene-description tool returns.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field, replace

from agent.lexicon import Lexicon, lexicon


class ParseError(ValueError):
    """The instruction has a word or a clause the parser cannot read; the message names both."""

    def __init__(self, message: str, word: str | None = None, clause: str | None = None):
        super().__init__(message)
        self.word = word
        self.clause = clause


@dataclass(frozen=True)
class Relation:
    """A spatial description of an object: ``rel`` (on, in, from, next_to, between, left_of, right_of,
    front_of, behind, under) to the objects ``refs``."""
    rel: str
    refs: tuple[NounPhrase, ...]


@dataclass(frozen=True)
class NounPhrase:
    text: str
    head: str | None = None  # the head noun as said, singular ("bowl", "drawer", "one")
    categories: tuple[str, ...] = ()  # LIBERO categories the head noun and its colour/material words allow
    part: str | None = None  # drawer | shelf | compartment | top | burner | inside | door: a part of ``owner``
    owner: NounPhrase | None = None  # what the part belongs to ("of the cabinet"), when said
    level: str | None = None  # where the part is on its owner: top/middle/bottom, front/back/left/right
    modifiers: tuple[str, ...] = ()  # position and size words: left right front back near far middle side …
    table: str | None = None  # a position said of the table itself ("from table center": middle)
    plural: bool = False
    count: int | None = None  # 2 for "both"/"two", -1 for "all"/"each"
    remaining: bool = False  # "the remaining", "the other", "the rest of"
    pronoun: str | None = None  # "it" / "them" (resolved by the parser before it returns)
    constraints: tuple[Relation, ...] = ()
    state: str | None = None  # "open"/"closed" when said ("the open drawer")
    name: str | None = None  # already grounded to a scene object/region (set by the planner, not the parser)
    stack: bool = False  # "them" after a stacking: the stack, moved by its bottom object

    @property
    def category(self) -> str | None:
        """The one category the words leave, if only one."""
        return self.categories[0] if len(self.categories) == 1 else None


@dataclass(frozen=True)
class Step:
    action: str  # place | open | close | turn_on | turn_off | swap
    obj: NounPhrase
    relation: str | None = None  # place: on | on_top | in | under | to | next_to | left_of | right_of | …
    dest: NounPhrase | None = None
    obj2: NounPhrase | None = None  # swap partner
    clause: str = ""


# ----- words ----------------------------------------------------------------------------------------
_CONTRACTIONS = {
    "that's": "that is", "it's": "it is", "there's": "there is", "what's": "what is", "i'd": "i would",
    "you'd": "you would", "we'd": "we would", "let's": "let us", "i'm": "i am", "you're": "you are",
    "they're": "they are", "we're": "we are", "i've": "i have", "you've": "you have", "we've": "we have",
    "don't": "do not", "doesn't": "does not", "can't": "can not", "cannot": "can not", "won't": "will not",
    "shouldn't": "should not", "isn't": "is not", "aren't": "are not", "mustn't": "must not",
    "i'll": "i will", "you'll": "you will", "we'll": "we will", "that'll": "that will",
}
_DETERMINERS = frozenset({"the", "a", "an", "this", "that", "these", "those", "some", "its", "their", "your"})
_PRONOUNS = {("it",): "it", ("this",): "it", ("that",): "it", ("them",): "them", ("they",): "them",
             ("these",): "them", ("those",): "them", ("both", "of", "them"): "them", ("all", "of", "them"): "them",
             ("each", "of", "them"): "them", ("them", "all"): "them", ("them", "both"): "them",
             ("the", "two", "of", "them"): "them", ("all", "three", "of", "them"): "them"}
_RELATIVE = (("that", "is"), ("which", "is"), ("that", "are"), ("which", "are"), ("that", "sits"),
             ("that", "sit"), ("which", "sits"), ("that", "rests"), ("that", "lies"), ("that", "stands"),
             ("currently",), ("sitting",), ("resting",), ("lying",), ("standing",), ("located",), ("placed",),
             ("kept",), ("stored",), ("that",), ("which",))
_MODALS = (("should",), ("must",), ("needs", "to"), ("need", "to"), ("has", "to"), ("have", "to"), ("is", "to"),
           ("are", "to"), ("will",), ("can",), ("ought", "to"), ("would",), ("could",), ("both",), ("all",),
           ("each",))
_BE = frozenset({"be", "is", "are", "get", "gets", "been"})
_WISH = (("i", "would", "like"), ("i", "want"), ("i", "need"), ("we", "would", "like"), ("we", "want"),
         ("we", "need"), ("i", "wish"), ("i", "would", "love"))
_RESULT = (("so", "that", "it", "is"), ("so", "that", "they", "are"), ("so", "that", "it"), ("so", "that", "they"),
           ("so", "it", "is"), ("so", "they", "are"), ("so", "it"), ("so", "they"))
_RESULT_VERBS = frozenset({"sits", "sit", "rests", "rest", "stands", "stand", "lies", "lie", "ends", "end", "is",
                           "are"})
_NEGATIONS = frozenset({"not", "never", "no", "nothing", "without"})


def tokenize(text: str) -> list[str]:
    """Lower-case words and the separators ',' ';' '.' (sentence ends), with contractions and
    possessives spelled out ("cabinet's" → "cabinet 's")."""
    s = text.lower().replace("’", "'").replace("‘", "'").replace("`", "'")
    s = re.sub(r"[\"“”()\[\]]", " ", s)
    s = re.sub(r"(?<=\w)-(?=\w)", " ", s)  # "yellow-and-white", "left-hand"
    for short, long in _CONTRACTIONS.items():
        s = re.sub(rf"(?<![\w']){re.escape(short)}(?![\w'])", long, s)
    s = re.sub(r"(?<=\w)'s(?![\w'])", " 's", s)
    s = re.sub(r"(?<=s)'(?=\s|$)", " 's", s)
    s = re.sub(r"[.!?]+", " . ", s)
    s = re.sub(r"[;:]", " ; ", s).replace(",", " , ")
    tokens = s.split()
    while tokens and tokens[-1] in (".", ",", ";"):
        tokens.pop()
    for t in tokens:
        if not re.fullmatch(r"[a-z0-9']+|[.,;]|'s", t):
            raise ParseError(f"cannot read {t!r} in {text!r}", word=t, clause=text)
    return tokens


def _starts(tokens: list[str], i: int, phrase: tuple[str, ...]) -> bool:
    return tuple(tokens[i:i + len(phrase)]) == phrase


def _longest(tokens: list[str], i: int, phrases: Iterable[tuple[str, ...]]) -> tuple[str, ...] | None:
    for p in phrases:  # the lexicon's phrase lists are longest first
        if _starts(tokens, i, p):
            return p
    return None


def _bases(word: str, lex: Lexicon) -> list[str]:
    """Base forms a verb form may have: itself, an irregular form, and the regular -s/-ed/-ing endings."""
    out = [word]
    if word in lex.inflections:
        out.append(lex.inflections[word])
    for suffix, add in (("ing", ""), ("ing", "e"), ("ed", ""), ("ed", "e"), ("d", ""), ("es", ""), ("s", "")):
        if word.endswith(suffix) and len(word) > len(suffix) + 1:
            stem = word[: -len(suffix)]
            out.append(stem + add)
            if add == "" and len(stem) > 2 and stem[-1] == stem[-2]:
                out.append(stem[:-1])  # "dropped", "stopping"
    return out


# ----- the lexicon's phrase tables, longest first ------------------------------------------------------
@dataclass(frozen=True)
class _Tables:
    verbs: tuple[tuple[str, ...], ...]
    preps: tuple[tuple[str, ...], ...]
    nouns: tuple[tuple[str, ...], ...]
    fillers: tuple[tuple[str, ...], ...]
    positions: tuple[tuple[str, ...], ...]
    and_nouns: frozenset[tuple[str, ...]]


_TABLES: dict[int, _Tables] = {}


def _tables(lex: Lexicon) -> _Tables:
    key = id(lex)
    if key not in _TABLES:
        def longest(phrases: Iterable[str]) -> tuple[tuple[str, ...], ...]:
            return tuple(sorted({tuple(p.split()) for p in phrases}, key=len, reverse=True))
        _TABLES[key] = _Tables(
            verbs=longest(lex.verbs), preps=longest(lex.prepositions), nouns=longest(lex.nouns),
            fillers=longest(lex.fillers), positions=longest(lex.positions),
            and_nouns=frozenset(tuple(n.split()) for n in lex.nouns if " and " in n))
    return _TABLES[key]


# ----- sentence → segments → clauses --------------------------------------------------------------------
@dataclass
class _Clause:
    action: str  # place | fetch | gather | open | close | turn_on | turn_off | swap
    verb: str
    conjuncts: list[list[str]]
    text: str
    order: str | None = None  # "after": done before the clause it leans on; "before": after it
    lead: bool = False  # the subordinate clause comes first in the sentence ("After turning …, place …")
    declarative: bool = False


def _protected(tokens: list[str], lex: Lexicon) -> set[int]:
    """Indices of an 'and' inside one phrase: a noun ("macaroni and cheese"), two colours of one thing
    ("the yellow and white mug"), and "between A and B"."""
    tb = _tables(lex)
    out: set[int] = set()
    for i, t in enumerate(tokens):
        if t != "and":
            continue
        if 0 < i < len(tokens) - 1 and tokens[i - 1] in lex.colours and tokens[i + 1] in lex.colours:
            out.add(i)
        for n in tb.and_nouns:
            k = n.index("and")
            if i >= k and _starts(tokens, i - k, n):
                out.add(i)
    for i, t in enumerate(tokens):
        if t == "between":
            for j in range(i + 1, len(tokens)):
                if tokens[j] in (",", ";", "."):
                    break
                if tokens[j] == "and" and j not in out:
                    out.add(j)
                    break
    return out


def _segments(tokens: list[str], lex: Lexicon) -> list[tuple[str, list[str]]]:
    """(what opened the segment, its words): separators end a segment; a subordinating word ("after",
    "before", "once") followed by a verb form starts one."""
    seps = lex.separators
    keep = _protected(tokens, lex)
    subs = lex.after_words | lex.before_words | {"prior"}
    out: list[tuple[str, list[str]]] = []
    cur: list[str] = []
    opened = ""
    i = 0
    while i < len(tokens):
        t = tokens[i]
        sep = None if i in keep else _longest(tokens, i, seps)
        if sep == ("next",) and i + 1 < len(tokens) and tokens[i + 1] == "to":
            sep = None  # "next to"
        if sep is not None or t == ".":
            if cur:
                out.append((opened, cur))
            cur, opened = [], " ".join(sep or (t,))
            i += len(sep or (t,))
            continue
        if t in subs and cur and i + 1 < len(tokens) and _subordinate_follows(tokens, i, lex):
            out.append((opened, cur))
            cur, opened = [], "(subordinate)"
        cur.append(t)
        i += 1
    if cur:
        out.append((opened, cur))
    return out


def _subordinate_follows(tokens: list[str], i: int, lex: Lexicon) -> bool:
    """Whether tokens[i] ("after", "before", "once", "when") opens a clause rather than a phrase."""
    j = i + (2 if tokens[i] == "prior" else 1) + (1 if tokens[i] == "as" else 0)
    rest = tokens[j:j + 3]
    if not rest:
        return False
    if rest[0] in ("you", "i", "we", "having"):
        return True
    firsts = {p[0] for p in _tables(lex).verbs}
    return rest[0].endswith("ing") and any(b in firsts for b in _bases(rest[0], lex))


def _verb_at(tokens: list[str], i: int, lex: Lexicon, gerund_only: bool = False) -> tuple[str, int] | None:
    """(the verb phrase's base form, how many words it takes) at tokens[i], if a verb of the lexicon."""
    if i >= len(tokens):
        return None
    first = tokens[i]
    if gerund_only and not (first.endswith("ing") or first in lex.inflections):
        return None
    for phrase in _tables(lex).verbs:
        if len(phrase) > 1 and tuple(tokens[i + 1:i + len(phrase)]) != phrase[1:]:
            continue
        if phrase[0] in _bases(first, lex):
            return " ".join(phrase), len(phrase)
    return None


def _strip_frames(words: list[str], lex: Lexicon) -> list[str]:
    changed = True
    while changed and words:
        changed = False
        head = _longest(words, 0, lex.frame_heads)
        if head is not None:
            words, changed = words[len(head):], True
        for tail in lex.frame_tails:
            if len(words) >= len(tail) and tuple(words[-len(tail):]) == tail:
                words, changed = words[: -len(tail)], True
                break
        while words and words[-1] in (",", ";"):
            words, changed = words[:-1], True
    return words


def _drop_fillers(words: list[str], lex: Lexicon) -> list[str]:
    out: list[str] = []
    i = 0
    tb = _tables(lex)
    while i < len(words):
        f = _longest(words, i, tb.fillers)
        if f is not None:
            i += len(f)
            continue
        out.append(words[i])
        i += 1
    return out


def _clause(opened: str, words: list[str], lex: Lexicon, text: str) -> _Clause | None | list[str]:
    """A clause from a segment's words, None for an empty segment, or the words back for a fragment (an
    argument of the clause before: "…, the center bowl on the plate")."""
    words = _drop_fillers(_strip_frames(words, lex), lex)
    if not words:
        return None
    for w in words:
        if w in _NEGATIONS:
            raise ParseError(f"cannot follow a negated request ({w!r} in {text!r})", word=w, clause=text)
    order, lead = None, False
    sub: tuple[str, ...] | None = next((s for s in (("as", "soon", "as"), ("prior", "to")) if _starts(words, 0, s)),
                                       None)
    if sub is None and words[0] in lex.after_words | lex.before_words:
        sub = (words[0],)
    if sub is not None and (opened in ("", ",", ";", ".", "(subordinate)") or opened.startswith("and")):
        order = "before" if " ".join(sub) in lex.before_words | {"prior to"} else "after"
        words = words[len(sub):]
        lead = opened in ("", ".")  # "After turning on the stove, place …": it opens its sentence
        for aux in (("you", "have"), ("you", "are", "done"), ("i", "have"), ("we", "have"), ("having",),
                    ("you",)):
            if _starts(words, 0, aux):
                words = words[len(aux):]
                break
    verb = _verb_at(words, 0, lex)
    if verb is not None:
        phrase, n = verb
        return _imperative(phrase, words[n:], lex, text, order, lead)
    split = _split_particle_verb(words, lex)
    if split is not None:
        phrase, rest = split
        return _imperative(phrase, rest, lex, text, order, lead)
    wish = next((w for w in _WISH if _starts(words, 0, w)), None)
    if wish is not None:
        return _wish(words[len(wish):], lex, text)
    decl = _declarative(words, lex, text)
    if decl is not None:
        decl.order, decl.lead = order, lead
        return decl
    if order is not None:
        raise ParseError(f"no action verb after {' '.join(sub or ())!r} in {text!r}", clause=text)
    return words


def _split_particle_verb(words: list[str], lex: Lexicon) -> tuple[str, list[str]] | None:
    """A verb whose particle comes after its object: "turn the stove on", "pull the drawer open", "pick the
    soup up" → ("turn on", the object's words)."""
    if len(words) < 3:
        return None
    for base in _bases(words[0], lex):
        for end in (1, 2):
            phrase = f"{base} {' '.join(words[-end:])}"
            if phrase in lex.verbs:
                return phrase, words[1:-end]
    return None


def _action(phrase: str, lex: Lexicon) -> str:
    return lex.verbs[phrase]


def _imperative(phrase: str, rest: list[str], lex: Lexicon, text: str, order: str | None = None,
                lead: bool = False) -> _Clause:
    action = _action(phrase, lex)
    base = phrase.split()[0]
    # a particle right after the verb or at the clause's end: "open up", "pick X up", "turn the stove on"
    if rest and rest[0] in lex.directional_particles:
        rest = rest[1:]
    if rest and len(phrase.split()) == 1:
        last = rest[-1]
        groups = lex.particles.get(last, frozenset())
        if base in groups or phrase in groups:
            rest = rest[:-1]
            if last in ("on", "off"):
                action = "turn_on" if last == "on" else "turn_off"
            elif last == "open":
                action = "open"
            elif last in ("shut", "closed"):
                action = "close"
    if action == "swap" and rest and rest[0] in ("on", "off"):
        action, rest = ("turn_on" if rest[0] == "on" else "turn_off"), rest[1:]
    return _Clause(action, phrase, [rest], text, order, lead)


def _participle(words: list[str], lex: Lexicon) -> tuple[int, str, int] | None:
    """(index, verb phrase, length) of the first past participle (or verb form) among words."""
    for i in range(len(words)):
        v = _verb_at(words, i, lex)
        if v is not None and (words[i].endswith("ed") or words[i] in lex.inflections or words[i] in ("put", "set",
                                                                                                      "shut")):
            return i, v[0], v[1]
    return None


def _wish(words: list[str], lex: Lexicon, text: str) -> _Clause:
    """"(I'd like) the wine bottle placed on the cabinet", "(I need) the top drawer opened"."""
    p = _participle(words, lex)
    if p is None:
        raise ParseError(f"no action verb in {text!r}", clause=text)
    i, phrase, n = p
    c = _imperative(phrase, words[:i] + words[i + n:], lex, text)
    c.declarative = True
    return c


def _declarative(words: list[str], lex: Lexicon, text: str) -> _Clause | None:
    """"the bowl goes on the plate", "the tomato sauce should be put in the basket", "the middle drawer
    needs to be opened": the subject is what the action is done to."""
    for i in range(1, len(words)):
        mod = next((m for m in _MODALS if _starts(words, i, m)), None)
        j = i + (len(mod) if mod else 0)
        if j < len(words) and lex.verbs.get(" ".join(words[j:j + 2])) == "go" or (
                j < len(words) and any(b in lex.verbs and lex.verbs[b] == "go" for b in _bases(words[j], lex))):
            n = 2 if lex.verbs.get(" ".join(words[j:j + 2])) == "go" else 1
            return _Clause("place", "go", [words[:i] + words[j + n:]], text, declarative=True)
        if j < len(words) and words[j] in _BE:
            p = _participle(words[j + 1:j + 3], lex)
            if p is not None and p[0] == 0:
                _, phrase, n = p
                c = _imperative(phrase, words[:i] + words[j + 1 + n:], lex, text)
                c.declarative = True
                return c
        if mod is not None:
            continue
    return None


# ----- noun phrases ---------------------------------------------------------------------------------------
@dataclass
class _Premodifiers:
    mods: list[str] = field(default_factory=list)
    colours: set[str] = field(default_factory=set)
    adjectives: set[str] = field(default_factory=set)
    state: str | None = None
    head: tuple[str, int, bool] | None = None


class _NP:
    """Reads one noun phrase from its words."""

    def __init__(self, lex: Lexicon, clause: str):
        self.lex = lex
        self.tb = _tables(lex)
        self.clause = clause

    def fail(self, message: str, word: str | None = None) -> ParseError:
        return ParseError(f"{message} in {self.clause!r}", word=word, clause=self.clause)

    def head_at(self, words: list[str], i: int) -> tuple[str, int, bool] | None:
        """(singular noun, words it takes, plural) of an object, part or 'one' noun at words[i]."""
        lex = self.lex
        for phrase in self.tb.nouns:
            n = len(phrase)
            got = tuple(words[i:i + n])
            if got == phrase:
                return " ".join(phrase), n, False
            if n and got[:-1] == phrase[:-1] and len(got) == n:
                last = got[-1]
                single = lex.plurals.get(last) or (last[:-2] if last.endswith("es") else None)
                for s in (single, last[:-1] if last.endswith("s") else None):
                    if s and phrase[-1] == s:
                        return " ".join(phrase), n, True
        w = words[i] if i < len(words) else ""
        if w in lex.part_nouns:
            return lex.part_nouns[w], 1, w != lex.part_nouns[w] or w.endswith("s") and w[:-1] in lex.part_nouns
        if w in ("one", "ones"):
            return "one", 1, w == "ones"
        return None

    def parse(self, words: list[str]) -> NounPhrase:
        words = [w for w in words if w not in (",",)]
        text = " ".join(words)
        while words and words[0] in ("of", "to", "with"):
            words = words[1:]
        if not words:
            raise self.fail("a noun phrase is missing")
        pron = _PRONOUNS.get(tuple(words))
        if pron is not None:
            return NounPhrase(text=text, pronoun=pron, plural=pron == "them")
        lex = self.lex
        count: int | None = None
        plural = remaining = False
        i = 0
        # quantifiers, numbers and determiners: "both of the", "all three", "the other two", "the rest of the"
        while i < len(words):
            w = words[i]
            if w in _DETERMINERS:
                i += 1
            elif w in lex.quantifiers:
                count, plural = lex.quantifiers[w], True
                i += 1
            elif w in lex.numbers and w != "one":
                count, plural = lex.numbers[w], True
                i += 1
            elif w == "of" and (count is not None or remaining):
                i += 1
            elif w in ("remaining", "other", "others", "rest", "leftover"):
                remaining = True
                i += 1
            else:
                break
        i, pre = self._premodifiers(words, i, text)
        mods, colours, adjectives, state, head = pre.mods, pre.colours, pre.adjectives, pre.state, pre.head
        if head is None:
            raise self.fail(f"no known object in {text!r}")
        noun, n, head_plural = head
        i += n
        plural = plural or head_plural
        # packaging after the noun ("the orange juice carton"); a possessive owner ("the cabinet's top drawer")
        while i < len(words) and words[i] in lex.packaging:
            i += 1
        owner: NounPhrase | None = None
        part = None
        if noun in lex.part_nouns.values() and (noun not in lex.nouns or _starts(words, i, ("of",))):
            part = noun  # "the top drawer", "the shelf of the cabinet" (a shelf is a fixture too)
        elif i < len(words) and (words[i] == "'s" or self._part_next(words, i)):
            owner = self._np(noun, colours, adjectives, mods, state, count, plural, remaining, text)
            if words[i] == "'s":
                i += 1
            count, plural, remaining = None, False, False
            i, pre = self._premodifiers(words, i, text)
            mods, colours, adjectives, state, h = pre.mods, pre.colours, pre.adjectives, pre.state, pre.head
            if h is None:
                raise self.fail(f"no part named after {' '.join(words[:i])!r}")
            part, i, plural = h[0], i + h[1], h[2]
            if part not in lex.part_nouns.values():
                raise self.fail(f"{part!r} is not a part of {owner.text!r}")
        post = words[i:]
        constraints, post_mods, table, of_owner, post_state = self._post(post, text)
        state = post_state or state
        mods += post_mods
        if part is not None:
            owner = owner or of_owner
            level = next((m for m in mods if m in ("top", "middle", "bottom", "front", "back", "left", "right")),
                         None)
            mods = [m for m in mods if m != level]
            if part == "door":
                return NounPhrase(text=text, head="door", categories=owner.categories if owner else (),
                                  part="door", owner=owner, state=state)
            return NounPhrase(text=text, head=part, part=part, owner=owner, level=level, modifiers=tuple(mods),
                              plural=plural, count=count, remaining=remaining, constraints=tuple(constraints),
                              state=state)
        if of_owner is not None:
            raise self.fail(f"cannot read 'of {of_owner.text}' after {noun!r}")
        np_ = self._np(noun, colours, adjectives, mods, state, count, plural, remaining, text)
        return replace(np_, constraints=tuple(constraints), table=table)

    def _premodifiers(self, words: list[str], i: int, text: str) -> tuple[int, _Premodifiers]:
        """The words before the head noun (positions, colours, sizes, materials, states, packaging "X of"),
        up to the head; the index is the head's."""
        lex = self.lex
        pre = _Premodifiers()
        while i < len(words):
            h = self.head_at(words, i)
            if (words[i] in lex.packaging and i + 1 < len(words) and words[i + 1] == "of"
                    and (h is None or h[1] == 1)):
                i += 2  # "the bottle of salad dressing": the dressing is the object
                continue
            if h is not None and not self._is_modifier_here(words, i, h):
                pre.head = h
                break
            w = words[i]
            pos = _longest(words, i, self.tb.positions)
            if pos is not None:
                pre.mods.append(lex.positions[" ".join(pos)])
                i += len(pos)
                continue
            if w in lex.colours:
                pre.colours.add(w)
            elif w in lex.sizes:
                pre.mods.append(lex.sizes[w])
            elif w in lex.adjectives:
                pre.adjectives.add(w)
            elif w in lex.states:
                pre.state = lex.states[w]
            elif w in lex.ordinals:
                raise self.fail(f"cannot ground an ordinal ({w!r})", w)
            elif w not in _DETERMINERS and w != "and":  # "the yellow and white mug"
                raise self.fail(f"unknown word {w!r} in {text!r}", w)
            i += 1
        return i, pre

    def _is_modifier_here(self, words: list[str], i: int, head: tuple[str, int, bool]) -> bool:
        """A noun used as a modifier of a later head ("the black bowl", "front" is no noun, but "top" is a
        part noun and a position word: "the top drawer")."""
        noun, n, _ = head
        w = words[i]
        if n == 1 and w in self.lex.positions and noun in self.lex.part_nouns.values():
            return self.head_at(words, i + 1) is not None  # "top drawer": top is the drawer's level
        return False

    def _part_next(self, words: list[str], i: int) -> bool:
        """A part noun right after an object noun: "the cabinet shelf", "the microwave door"."""
        w = words[i]
        return w in self.lex.part_nouns and (i + 1 == len(words) or words[i + 1] not in ("of",))

    def _np(self, noun: str, colours: set[str], adjectives: set[str], mods: list[str],
            state: str | None, count: int | None, plural: bool, remaining: bool, text: str) -> NounPhrase:
        lex = self.lex
        if noun == "one":
            return NounPhrase(text=text, head="one", modifiers=tuple(mods), plural=plural, count=count,
                              remaining=remaining, state=state)
        cats = []
        for c in lex.categories_of(noun):
            cat = lex.categories[c]
            if colours and colours != set(cat.colours):
                continue
            if adjectives - cat.adjectives - cat.colours:
                continue
            cats.append(c)
        if not cats:
            said = " ".join(sorted(colours | adjectives))
            raise self.fail(f"no {noun} in the lexicon is {said!r}", said)
        return NounPhrase(text=text, head=noun, categories=tuple(cats), modifiers=tuple(mods), plural=plural,
                          count=count, remaining=remaining, state=state)

    def _post(self, words: list[str], text: str
              ) -> tuple[list[Relation], list[str], str | None, NounPhrase | None, str | None]:
        """Post-nominal descriptions: spatial relations, position phrases ("at the back", "on the left",
        "in the center of the table", "from table center") and an "of" owner."""
        lex = self.lex
        constraints: list[Relation] = []
        mods: list[str] = []
        table = state = None
        owner = None
        i = 0
        while i < len(words):
            rel = next((r for r in _RELATIVE if _starts(words, i, r)), None)
            if rel is not None:
                i += len(rel)
                continue
            w = words[i]
            if w in lex.states:
                state = lex.states[w]
                i += 1
                continue
            if w == "of":
                owner = self.parse(words[i + 1:])
                break
            # a position phrase: [at|in|on|to|from] [the] POSITION [side|hand side|end] [of the table]
            j = i
            if words[j] in ("at", "in", "on", "to", "from", "toward", "towards"):
                j += 1
            if j < len(words) and words[j] == "the":
                j += 1
            pos = _longest(words, j, self.tb.positions) if j < len(words) else None
            if pos is not None and self.head_at(words, j + len(pos)) is not None:
                pos = None  # "in the top drawer": a position word of the next noun, read below
            if pos is not None and j > i:
                k = j + len(pos)
                while k < len(words) and words[k] in ("side", "hand", "end", "part", "corner", "edge"):
                    k += 1
                if _starts(words, k, ("of", "the", "table")):
                    table, k = lex.positions[" ".join(pos)], k + 3
                elif _starts(words, k, ("of", "table")):
                    table, k = lex.positions[" ".join(pos)], k + 2
                elif k < len(words) and words[k] == "of":
                    pos = None  # "on the left side of the plate": a relation, read below
                if pos is not None:
                    if table is None:
                        mods.append(lex.positions[" ".join(pos)])
                    i = k
                    continue
            if words[i] in ("table", "the") and _starts(words, i, ("table", "center")) or _starts(
                    words, i, ("table", "centre")):
                table, i = "middle", i + 2
                continue
            prep = _longest(words, i, self.tb.preps)
            if prep is None:
                raise self.fail(f"unknown word {w!r} in {text!r}", w)
            rel_name = lex.prepositions[" ".join(prep)]
            rest = words[i + len(prep):]
            if _starts(rest, 0, ("table", "center")) or _starts(rest, 0, ("the", "table", "center")):
                table = "middle"
                i += len(prep) + (2 if rest[0] == "table" else 3)
                continue
            if rel_name == "between":
                refs = _split_and(rest)
                if len(refs) != 2:
                    raise self.fail(f"'between' needs two things in {text!r}")
                constraints.append(Relation("between", tuple(self.parse(r) for r in refs)))
                break
            ref = self.parse(rest)
            if ref.table is not None and ref.head is None:
                table = ref.table
                break
            constraints.append(Relation(_DESCRIBING.get(rel_name, rel_name), (ref,)))
            break  # the phrase's noun phrase took the rest of the words
        return constraints, mods, table, owner, state


# what a destination preposition says when it describes where an object already is
_DESCRIBING = {"on_top": "on", "directional": "on"}


def _split_and(words: list[str]) -> list[list[str]]:
    """Conjuncts joined by 'and', except an 'and' inside one phrase (see _protected)."""
    keep = _protected(words, lexicon())
    out: list[list[str]] = [[]]
    for i, w in enumerate(words):
        if w == "and" and out[-1] and i not in keep:
            out.append([])
        else:
            out[-1].append(w)
    return [o for o in out if o]


# ----- conjuncts: objects and destinations -----------------------------------------------------------
_PLACE_RELS = ("on_top", "on", "in", "under", "next_to", "left_of", "right_of", "front_of", "behind", "between",
               "directional")


def _strip_result(words: list[str], lex: Lexicon) -> list[str]:
    """'the plate so (that) it sits in front of the stove' → 'the plate in front of the stove'."""
    for i in range(len(words)):
        r = next((r for r in _RESULT if _starts(words, i, r)), None)
        if r is not None:
            k = i + len(r)
            if k < len(words) and words[k] in _RESULT_VERBS:
                k += 1
                if k < len(words) and words[k] == "up":
                    k += 1
            return words[:i] + words[k:]
    return words


def _drop_particles(words: list[str], lex: Lexicon) -> list[str]:
    """Directional particles before a preposition or at the end: "up on top of", "down on", "over to"."""
    tb = _tables(lex)
    return [w for i, w in enumerate(words) if not (
        w in lex.directional_particles and (i + 1 == len(words) or _longest(words, i + 1, tb.preps) is not None))]


def _split_destination(words: list[str], lex: Lexicon, np_reader: _NP, directional_only: bool = False
                       ) -> tuple[list[str], str | None, list[str] | None]:
    """(object words, relation, destination words): the last spatial phrase whose object is a noun
    phrase or a pronoun. With ``directional_only`` only into/onto/to count."""
    tb = _tables(lex)
    found = []
    i = 0
    while i < len(words):
        p = _longest(words, i, tb.preps)
        if p is not None:
            found.append((i, len(p), lex.prepositions[" ".join(p)], " ".join(p)))
            i += len(p)
        else:
            i += 1
    for start, n, rel, phrase in reversed(found):
        if rel not in _PLACE_RELS:
            continue
        if directional_only and rel != "directional" and phrase not in ("into", "onto", "on to", "in to"):
            continue
        obj, dest = words[:start], words[start + n:]
        if not dest:
            continue
        try:
            np_ = _destination_phrase(rel, dest, np_reader)
        except ParseError:
            continue
        if np_.head is None and np_.pronoun is None and not np_.constraints:
            continue
        if phrase in ("into", "inside", "inside of", "in to", "within"):
            rel = "in"
        elif phrase in ("onto", "on to"):
            rel = "on"
        elif rel == "directional":
            rel = "to"
        return obj, rel, dest
    return words, None, None


# ----- the sentence ---------------------------------------------------------------------------------------
@dataclass
class _Context:
    mentions: list[tuple[NounPhrase, str]] = field(default_factory=list)  # (phrase, role) in textual order
    pending: list[NounPhrase] = field(default_factory=list)  # taken, awaiting a destination
    last_moved: list[NounPhrase] = field(default_factory=list)
    last_stack: NounPhrase | None = None  # the bottom of the last stack made ("them" moves it)


def _openable(np_: NounPhrase, lex: Lexicon) -> bool:
    if np_.part in ("drawer", "door"):
        return True
    return any(lex.categories[c].openable for c in np_.categories)


def _switchable(np_: NounPhrase, lex: Lexicon) -> bool:
    return any(lex.categories[c].switch for c in np_.categories)


def parse(instruction: str) -> list[Step]:
    """The ordered steps of an instruction. Raises ParseError naming the word and clause it cannot read."""
    lex = lexicon()
    tokens = tokenize(instruction)
    if not tokens:
        raise ParseError("empty instruction", clause=instruction)
    clauses: list[_Clause] = []
    held: list[list[str]] = []  # fragments before any clause ("the soup and the butter both belong …")
    for opened, words in _segments(tokens, lex):
        text = " ".join(words)
        c = _clause(opened, words, lex, text)
        if c is None:
            continue
        if isinstance(c, list):
            if clauses and not clauses[-1].declarative or clauses and clauses[-1].conjuncts:
                clauses[-1].conjuncts.append(c)
                clauses[-1].text += ", " + " ".join(c)
            else:
                held.append(c)
            continue
        if held:
            if not c.declarative:
                raise _no_verb(held[0])
            c.conjuncts = held + c.conjuncts
            held = []
        clauses.append(c)
    if held:
        raise _no_verb(held[0])
    if not clauses:
        raise ParseError(f"no steps in instruction {instruction!r}", clause=instruction)
    ctx = _Context()
    groups: list[list[Step]] = []
    for k, c in enumerate(clauses):
        later_pronoun = any(_refers_back(d) for d in clauses[k + 1:k + 2])
        groups.append(_steps(c, ctx, lex, later_pronoun))
    if ctx.pending:
        raise ParseError(f"no destination given for {', '.join(p.text for p in ctx.pending)}",
                         clause=clauses[-1].text)
    # subordinate clauses: "M after S" and "before S, M" run S first
    order = list(range(len(clauses)))
    for k, c in enumerate(clauses):
        if c.order == "after" and not c.lead and k > 0:
            pos = order.index(k)
            order.insert(pos - 1, order.pop(pos))
        elif c.order == "before" and c.lead and k + 1 < len(clauses):
            pos = order.index(k)
            order.insert(pos + 1, order.pop(pos))
    steps = [s for k in order for s in groups[k]]
    if not steps:
        raise ParseError(f"no steps in instruction {instruction!r}", clause=instruction)
    return steps


def _no_verb(fragment: list[str]) -> ParseError:
    """A clause with no verb the parser knows. Unless it opens with a determiner (a noun phrase with its verb
    missing), its first word stands where the verb would: name it, as every other refusal names its word."""
    text = " ".join(fragment)
    if fragment[0] in _DETERMINERS:
        return ParseError(f"no action verb in clause {text!r}", clause=text)
    return ParseError(f"no action verb in clause {text!r}: {fragment[0]!r} is not a verb the parser knows",
                      word=fragment[0], clause=text)


def _refers_back(c: _Clause) -> bool:
    """Whether a clause's object is a pronoun or missing: what the clause before took is what it moves."""
    if c.action not in ("place",):
        return False
    first = [w for w in (c.conjuncts[0] if c.conjuncts else []) if w not in _DETERMINERS]
    return not first or first[0] in ("it", "them", "they", "both", "all", "each", "these", "those", "one")


def _steps(c: _Clause, ctx: _Context, lex: Lexicon, later_pronoun: bool) -> list[Step]:
    reader = _NP(lex, c.text)
    conj = [_drop_particles(_strip_result(_drop_fillers(w, lex), lex), lex) for w in c.conjuncts]
    conj = [w for w in conj if w]
    if c.action == "swap":
        return [_swap(conj, reader, ctx, c.text)]
    if c.action in ("open", "close", "turn_on", "turn_off"):
        out = []
        for words in _object_lists(conj):
            np_ = _resolve_articulated(reader.parse(words), c.action, ctx, lex, c.text)
            ctx.mentions.append((np_, "articulated"))
            out.append(Step(c.action, np_, clause=c.text))
        if not out:
            raise ParseError(f"nothing to {c.action.replace('_', ' ')} in {c.text!r}", clause=c.text)
        return out
    if c.action in ("fetch", "gather"):
        return _fetch(c, conj, reader, ctx, lex, later_pronoun)
    if c.action in ("place", "go"):
        return _place(c, conj, reader, ctx, lex)
    raise ParseError(f"cannot {c.verb} in {c.text!r}", word=c.verb, clause=c.text)


def _object_lists(conj: list[list[str]]) -> list[list[str]]:
    out: list[list[str]] = []
    for words in conj:
        out += _split_and(words) if "between" not in words else [words]
    return out


def _bare_preposition(words: list[str], lex: Lexicon) -> list[str]:
    """'put the bowl inside' / 'place the middle bowl in': the place is the thing named before ('it')."""
    if words and words[-1] in ("inside", "in", "into", "onto", "on", "within", "atop"):
        return words + ["it"]
    if len(words) >= 2 and words[-2:] == ["on", "top"]:
        return words[:-1] + ["top", "of", "it"]
    return words


def _place(c: _Clause, conj: list[list[str]], reader: _NP, ctx: _Context, lex: Lexicon) -> list[Step]:
    out: list[Step] = []
    waiting: list[NounPhrase] = []  # conjuncts before their shared destination
    for words in conj:
        words = _bare_preposition(words, lex)
        obj_words, rel, dest_words = _split_destination(words, lex, reader)
        objs = [reader.parse(w) for w in _split_and(obj_words)] if obj_words else []
        if rel is None:
            if not objs:
                raise ParseError(f"nothing to {c.verb} in {c.text!r}", clause=c.text)
            waiting += objs
            continue
        dest = _destination_phrase(rel, dest_words, reader)  # type: ignore[arg-type]
        movers = waiting + objs
        waiting = []
        movers = _resolve_movers(movers, ctx, c.text)
        for o in movers:
            ctx.mentions.append((o, "moved"))
        dest = _resolve_place(dest, movers, ctx, lex, c.text)
        ctx.mentions.append((dest, "dest"))
        _count_both(movers, c.text)
        for o in _spread(movers):
            out.append(Step("place", o, relation=rel, dest=dest, obj2=None, clause=c.text))
        ctx.last_moved = movers
        stacked = rel in ("on", "on_top") and dest.categories and not dest.part and movers and all(
            m.categories and not m.part for m in movers)
        ctx.last_stack = dest if stacked and any(lex.categories[x].nests for x in dest.categories) else None
    if waiting:
        if c.declarative:
            raise ParseError(f"no destination given for {', '.join(w.text for w in waiting)}", clause=c.text)
        ctx.pending += _resolve_movers(waiting, ctx, c.text)
        for o in waiting:
            ctx.mentions.append((o, "moved"))
    return out


def _destination_phrase(rel: str, words: list[str], reader: _NP) -> NounPhrase:
    """The destination's phrase; "between A and B" is a place described by its two neighbours."""
    if rel == "between":
        refs = _split_and(words)
        if len(refs) != 2:
            raise reader.fail(f"'between' needs two things, not {' '.join(words)!r}")
        return NounPhrase(text="between " + " ".join(words),
                          constraints=(Relation("between", tuple(reader.parse(r) for r in refs)),))
    return reader.parse(words)


def _count_both(movers: list[NounPhrase], clause: str) -> None:
    """'both the soup and the sauce': the quantifier counts the conjuncts."""
    if len(movers) > 1 and movers[0].count == 2 and movers[0].head and not movers[0].text.split()[-1].endswith("s"):
        if len(movers) != 2:
            raise ParseError(f"'both' names {len(movers)} things in {clause!r}", clause=clause)


def _spread(movers: list[NounPhrase]) -> list[NounPhrase]:
    if len(movers) > 1:
        # "both the soup and the sauce": each conjunct is one object, the quantifier was theirs
        return [replace(m, count=None, plural=m.plural and m.text.split()[-1].endswith("s")) if m.count == 2
                and not m.text.split()[-1].endswith("s") else m for m in movers]
    return movers


def _fetch(c: _Clause, conj: list[list[str]], reader: _NP, ctx: _Context, lex: Lexicon,
           later_pronoun: bool) -> list[Step]:
    """Verbs of taking: the objects are held until a destination comes; a directional phrase is one
    ("get the butter into the basket"), and so is a gathering verb's place when nothing later gives one."""
    out: list[Step] = []
    for words in conj:
        obj_words, rel, dest_words = _split_destination(
            words, lex, reader, directional_only=not (c.action == "gather" and not later_pronoun))
        if rel is not None and obj_words:
            place = _Clause("place", c.verb, [obj_words + _prep_words(rel) + dest_words], c.text)  # type: ignore
            out += _place(place, place.conjuncts, reader, ctx, lex)
            continue
        objs = _resolve_movers([reader.parse(w) for w in _split_and(words)], ctx, c.text)
        for o in objs:
            ctx.mentions.append((o, "moved"))
        ctx.pending += objs
    return out


def _prep_words(rel: str) -> list[str]:
    return {"on": ["onto"], "in": ["into"], "to": ["to"], "on_top": ["on", "top", "of"], "under": ["under"],
            "next_to": ["next", "to"], "left_of": ["to", "the", "left", "of"], "right_of": ["to", "the", "right", "of"],
            "front_of": ["in", "front", "of"], "behind": ["behind"], "between": ["between"]}[rel]


def _swap(conj: list[list[str]], reader: _NP, ctx: _Context, clause: str) -> Step:
    words = [w for ws in conj for w in ws + ["and"]][:-1]
    for lead in (("the", "positions", "of"), ("the", "position", "of"), ("the", "places", "of"), ("the", "place", "of"),
                 ("positions", "of"), ("places", "of"), ("the", "spots", "of"), ("the", "locations", "of")):
        if _starts(words, 0, lead):
            words = words[len(lead):]
            break
    while words and words[-1] in ("around", "round", "over", "positions", "places", "spots"):
        words = words[:-1]
    parts = _split_and(words)
    if len(parts) == 1 and "with" in parts[0]:
        k = parts[0].index("with")
        parts = [parts[0][:k], parts[0][k + 1:]]
    if len(parts) != 2:
        raise ParseError(f"a swap needs two things in {clause!r}", clause=clause)
    a, b = (reader.parse(p) for p in parts)
    a, b = (_resolve_one(x, ctx) for x in (a, b))
    ctx.mentions += [(a, "moved"), (b, "moved")]
    return Step("swap", a, obj2=b, clause=clause)


# ----- antecedents ------------------------------------------------------------------------------------
def _resolve_one(np_: NounPhrase, ctx: _Context, role: str | None = None) -> NounPhrase:
    """'the right one': the head of the nearest mention (of the same role when there is one)."""
    if np_.head != "one":
        return np_
    pool = [m for m, r in reversed(ctx.mentions) if m.head and m.head != "one" and (role is None or r == role)]
    pool = pool or [m for m, _ in reversed(ctx.mentions) if m.head and m.head != "one"]
    if not pool:
        raise ParseError(f"'one' refers to nothing in {np_.text!r}", word="one", clause=np_.text)
    ref = pool[0]
    return replace(np_, head=ref.head, categories=ref.categories, part=ref.part,
                   owner=ref.owner if ref.part else None, level=np_.level if ref.part is None else (
                       next((m for m in np_.modifiers if m in ("top", "middle", "bottom", "front", "back", "left",
                                                              "right")), None)),
                   modifiers=tuple(m for m in np_.modifiers if ref.part is None or m not in (
                       "top", "middle", "bottom", "front", "back", "left", "right")))


def _resolve_movers(objs: list[NounPhrase], ctx: _Context, clause: str) -> list[NounPhrase]:
    out: list[NounPhrase] = []
    for o in objs:
        if o.pronoun:
            if ctx.pending:
                got = ctx.pending if o.pronoun == "them" else ctx.pending[-1:]
                ctx.pending = [] if o.pronoun == "them" else ctx.pending[:-1]
            elif o.pronoun == "them" and ctx.last_stack is not None:
                got = [replace(ctx.last_stack, stack=True)]
            elif ctx.last_moved:
                got = ctx.last_moved if o.pronoun == "them" else ctx.last_moved[-1:]
            else:
                raise ParseError(f"{o.text!r} refers to nothing in {clause!r}", word=o.text, clause=clause)
            out += got
        else:
            out.append(_resolve_one(o, ctx, "moved"))
    if ctx.pending and out and not any(o.pronoun for o in objs):
        out = ctx.pending + out  # "take the book and the mug and put the mug …": the held ones go too
        ctx.pending = []
    return out


def _resolve_place(dest: NounPhrase, movers: list[NounPhrase], ctx: _Context, lex: Lexicon, clause: str) -> NounPhrase:
    if dest.pronoun:
        for m, _ in reversed(ctx.mentions):
            if m not in movers and m.pronoun is None:
                return m
        raise ParseError(f"{dest.text!r} refers to nothing in {clause!r}", word=dest.text, clause=clause)
    dest = _resolve_one(dest, ctx, "dest")
    constraints = tuple(Relation(r.rel, tuple(_resolve_one(x, ctx) for x in r.refs)) for r in dest.constraints)
    return replace(dest, constraints=constraints)


def _resolve_articulated(np_: NounPhrase, action: str, ctx: _Context, lex: Lexicon, clause: str) -> NounPhrase:
    fits = _switchable if action in ("turn_on", "turn_off") else _openable
    if np_.pronoun:
        for m, _ in reversed(ctx.mentions):
            if m.pronoun is None and fits(m, lex):
                return m
        raise ParseError(f"cannot tell what {np_.text!r} refers to in {clause!r}", word=np_.text, clause=clause)
    np_ = _resolve_one(np_, ctx)
    if not fits(np_, lex) and np_.part is None:
        raise ParseError(f"cannot {action.replace('_', ' ')} {np_.text!r} in {clause!r}", clause=clause)
    return np_
