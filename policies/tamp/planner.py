"""pyperplan behind one function: domain + problem text → a plan, or OutOfCompetence with the reason.

Greedy best-first search with the hFF heuristic (FACTS.md: fast enough, A* is not). When there is
no plan, the reason names the goal facts that are unreachable and, for each, the perceived facts it
needs that no action can achieve and that the scene does not give (e.g. ``is-open`` of a closed
drawer, also when the object to carry lies in it), so the agent reads why before anything moves —
and ``details["blocked_by"]`` lists those facts for an agent that can establish them another way
(another policy opens the drawer).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache
from itertools import product
from pathlib import Path
from typing import Any

from core.errors import OutOfCompetence

DOMAIN_FILE = Path(__file__).with_name("domain.pddl")


@dataclass(frozen=True)
class PlanStep:
    action: str  # pick | pick-from | pick-laden | place-on | place-on-roomy | place-in | stack | lay-on
    args: tuple[str, ...]

    def __str__(self) -> str:
        return f"({self.action} {' '.join(self.args)})"


@lru_cache(maxsize=1)
def domain_text() -> str:
    return DOMAIN_FILE.read_text()


def _parse(domain: str, problem: str) -> tuple[Any, Any]:
    from pyperplan.pddl.parser import Parser

    parser = Parser(None)
    parser.domInput = domain
    parser.probInput = problem
    dom = parser.parse_domain(read_from_file=False)
    return dom, parser.parse_problem(dom, read_from_file=False)


def plan(problem: str, domain: str | None = None, max_seconds: float = 10.0) -> list[PlanStep]:
    """Solve with pyperplan (GBFS + hFF). Raises OutOfCompetence when no plan exists."""
    from pyperplan import grounding
    from pyperplan.heuristics.relaxation import hFFHeuristic
    from pyperplan.search import greedy_best_first_search

    domain = domain or domain_text()
    log = logging.getLogger("pyperplan")
    previous = logging.root.level
    logging.root.setLevel(max(previous, logging.WARNING))  # pyperplan logs every search step at INFO
    try:
        dom, prob = _parse(domain, problem)
        task = grounding.ground(prob)
        start = time.monotonic()
        solution = greedy_best_first_search(task, hFFHeuristic(task))
        elapsed = time.monotonic() - start
    finally:
        logging.root.setLevel(previous)
    del log
    if solution is None:
        needed = {_fact(g): static_blockers(dom, prob, _fact(g)) for g in prob.goal}
        blocked = sorted({f for facts in needed.values() for f in facts or ()})
        raise OutOfCompetence(f"the TAMP planner found no plan: {explain_failure(dom, prob, needed)}",
                              details={"reason": "no_plan", "problem": problem,
                                       "blocked_by": [list(f) for f in blocked]})
    if elapsed > max_seconds:  # a plan that took this long is a sign of a malformed problem
        logging.getLogger(__name__).warning("pyperplan took %.1f s", elapsed)
    steps = []
    for op in solution:
        parts = op.name.strip("()").split()
        steps.append(PlanStep(parts[0], tuple(parts[1:])))
    return steps


Fact = tuple[str, ...]
# Static in the domain (no action achieves it) yet a state of the world that another policy can change
# (a drawer opened by a learned policy). The other static predicates are what a type is (graspable,
# surface, roomy …): a plan that needs one of those missing has no way out, so it is no blocker to name.
PERCEIVED_STATE = ("is-open",)


def _fact(p: Any) -> Fact:
    return (p.name, *(a for a, _ in p.signature))


def explain_failure(dom: Any, prob: Any, needed: dict[Fact, list[Fact] | None] | None = None) -> str:
    """Why a goal is unreachable, in terms of the domain's actions and the perceived facts. ``needed``:
    each goal fact's :func:`static_blockers`, when the caller has them already."""
    init = {_fact(p) for p in prob.initial_state}
    added = {eff.name for a in dom.actions.values() for eff in a.effect.addlist}
    reasons = []
    for g in prob.goal:
        fact = _fact(g)
        if fact in init:
            continue
        text = "(" + " ".join(fact) + ")"
        achievers = [a for a in dom.actions.values() if any(e.name == g.name for e in a.effect.addlist)]
        if not achievers:
            reasons.append(f"no action of the domain achieves {text} "
                           f"(its actions: {', '.join(sorted(dom.actions))}); it has no model of that interaction")
            continue
        lacking = needed[fact] if needed is not None and fact in needed else static_blockers(dom, prob, fact)
        if lacking:
            reasons.append(f"{text} is unreachable: it needs {', '.join('(' + ' '.join(f) + ')' for f in lacking)}, "
                           "which the perceived scene does not give and no action of the domain achieves")
            continue
        blocked = []
        for a in achievers:
            eff = next(e for e in a.effect.addlist if e.name == g.name)
            binding = {var: val for (var, _), val in zip(eff.signature, fact[1:], strict=True)}
            for pre in a.precondition:
                if pre.name in added:
                    continue
                args = tuple(binding.get(v, v) for v, _ in pre.signature)
                if all(not x.startswith("?") for x in args) and (pre.name, *args) not in init:
                    blocked.append(f"{a.name} needs ({' '.join((pre.name, *args))}), which the perceived "
                                   "scene does not give and no action achieves")
        reasons.append(f"{text} is unreachable: " + ("; ".join(blocked) if blocked else
                                                     "no sequence of the domain's actions reaches it"))
    return "; ".join(reasons) or "the goal is unreachable from the perceived state"


def _is_a(t: Any, wanted: Any) -> bool:
    names = {w.name for w in wanted}
    while t is not None:
        if t.name in names:
            return True
        t = t.parent
    return False


def static_blockers(dom: Any, prob: Any, fact: Fact, depth: int = 3) -> list[Fact] | None:
    """The fewest missing perceived-state facts (:data:`PERCEIVED_STATE`) that ``fact`` needs, by regression
    through the actions' preconditions (delete effects ignored, ``depth`` actions deep): [] when the
    relaxed problem reaches it, None when no such set would do (a missing type fact, a cycle, the depth)."""
    init = {_fact(p) for p in prob.initial_state}
    added = {eff.name for a in dom.actions.values() for eff in a.effect.addlist}
    objects = prob.objects

    def bindings(action: Any, eff: Any, target: Fact) -> Iterator[dict[str, str]]:
        bound = {var: val for (var, _), val in zip(eff.signature, target[1:], strict=True)}
        if any(v in bound and not _is_a(objects.get(bound[v]), types) for v, types in action.signature):
            return
        free = [(v, types) for v, types in action.signature if v not in bound]
        for combo in product(*[[o for o, t in objects.items() if _is_a(t, types)] for _, types in free]):
            yield {**bound, **{v: o for (v, _), o in zip(free, combo, strict=True)}}

    def need(f: Fact, left: int, seen: frozenset[Fact]) -> frozenset[Fact] | None:
        if f in init:
            return frozenset()
        if f[0] not in added:
            return frozenset([f]) if f[0] in PERCEIVED_STATE else None
        if left == 0 or f in seen:
            return None
        best: frozenset[Fact] | None = None
        for action in dom.actions.values():
            for eff in (e for e in action.effect.addlist if e.name == f[0]):
                for b in bindings(action, eff, f):
                    total: frozenset[Fact] | None = frozenset()
                    for pre in action.precondition:
                        sub = need((pre.name, *(b[v] for v, _ in pre.signature)), left - 1, seen | {f})
                        total = None if sub is None or total is None else total | sub
                        if total is None:
                            break
                    if total is not None and (best is None or len(total) < len(best)):
                        best = total
                        if not best:
                            return best
        return best

    out = need(fact, depth, frozenset())
    return None if out is None else sorted(out)
