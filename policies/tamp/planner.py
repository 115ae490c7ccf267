"""pyperplan behind one function: domain + problem text → a plan, or OutOfCompetence with the reason.

Greedy best-first search with the hFF heuristic (FACTS.md: fast enough, A* is not). When there is
no plan, the reason names the goal facts that are unreachable and, for each, the precondition that
no action can achieve and that the perceived scene does not give (e.g. ``is-open`` of a closed
drawer), so the agent reads why before anything moves.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from core.errors import OutOfCompetence

DOMAIN_FILE = Path(__file__).with_name("domain.pddl")


@dataclass(frozen=True)
class PlanStep:
    action: str  # pick | pick-from | place-on | place-on-roomy | place-in | stack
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
        raise OutOfCompetence(f"the TAMP planner found no plan: {explain_failure(dom, prob)}",
                              details={"reason": "no_plan", "problem": problem})
    if elapsed > max_seconds:  # a plan that took this long is a sign of a malformed problem
        logging.getLogger(__name__).warning("pyperplan took %.1f s", elapsed)
    steps = []
    for op in solution:
        parts = op.name.strip("()").split()
        steps.append(PlanStep(parts[0], tuple(parts[1:])))
    return steps


def explain_failure(dom: Any, prob: Any) -> str:
    """Why a goal is unreachable, in terms of the domain's actions and the perceived facts."""
    init = {(p.name, *(a for a, _ in p.signature)) for p in prob.initial_state}
    added = {eff.name for a in dom.actions.values() for eff in a.effect.addlist}
    reasons = []
    for g in prob.goal:
        fact = (g.name, *(a for a, _ in g.signature))
        if fact in init:
            continue
        text = "(" + " ".join(fact) + ")"
        achievers = [a for a in dom.actions.values() if any(e.name == g.name for e in a.effect.addlist)]
        if not achievers:
            reasons.append(f"no action of the domain achieves {text} "
                           f"(its actions: {', '.join(sorted(dom.actions))}); it has no model of that interaction")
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
