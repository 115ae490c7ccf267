"""Goal predicates: parsing BDDL-style strings and checking them with LIBERO's own predicate functions.

Success and progress must come from the simulator's checks (DESIGN.md), so nothing here
re-implements geometry: a predicate string is parsed into LIBERO's ``[name, arg, ...]`` form and
handed to LIBERO's ``eval_predicate_fn`` with the env's object states.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

from core.errors import InvalidInput, NotFound
from sim.types import GoalStatus, PredicateStatus

# LIBERO's predicate names (lower case) -> display form, with their arity.
PREDICATES: dict[str, tuple[str, int]] = {
    "on": ("On", 2),
    "in": ("In", 2),
    "open": ("Open", 1),
    "close": ("Close", 1),
    "turnon": ("TurnOn", 1),
    "turnoff": ("TurnOff", 1),
    "up": ("Up", 1),
}

_TOKEN = re.compile(r"^\(\s*([A-Za-z]+)((?:\s+[A-Za-z0-9_.\-]+)+)\s*\)$")


class UnknownObject(NotFound):
    kind = "object"


def parse_predicate(text: str) -> list[str]:
    """'(On akita_black_bowl_1 plate_1)' -> ['on', 'akita_black_bowl_1', 'plate_1']."""
    if not isinstance(text, str):
        raise InvalidInput(f"a predicate must be a string, got {text!r}", field="predicates")
    m = _TOKEN.match(text.strip())
    if not m:
        raise InvalidInput(f"malformed predicate {text!r}; expected e.g. '(On bowl_1 plate_1)'",
                           field="predicates")
    name = m.group(1).lower()
    args = m.group(2).split()
    if name not in PREDICATES:
        raise InvalidInput(f"unknown predicate {m.group(1)!r}; one of "
                           f"{', '.join(v[0] for v in PREDICATES.values())}", field="predicates")
    arity = PREDICATES[name][1]
    if len(args) != arity:
        raise InvalidInput(f"{PREDICATES[name][0]} takes {arity} argument(s), got {len(args)} in {text!r}",
                           field="predicates")
    return [name, *args]


def format_predicate(state: Sequence[str]) -> str:
    """LIBERO's parsed form back to the display string."""
    name = PREDICATES.get(state[0].lower(), (state[0], 0))[0]
    return "(" + " ".join([name, *state[1:]]) + ")"


def check(env: Any, state: Sequence[str]) -> bool:
    """Truth of one parsed predicate, by LIBERO's own predicate function on the env's object states."""
    from libero.libero.envs.predicates import eval_predicate_fn

    states = env.object_states_dict
    for arg in state[1:]:
        if arg not in states:
            raise UnknownObject(arg, states, field="predicates")
    return bool(eval_predicate_fn(state[0].lower(), *[states[a] for a in state[1:]]))


def evaluate(env: Any, predicates: Sequence[str]) -> list[PredicateStatus]:
    parsed = [parse_predicate(p) for p in predicates]  # validate all before evaluating any
    return [PredicateStatus(format_predicate(s), check(env, s)) for s in parsed]


def goal_predicates(env: Any) -> list[list[str]]:
    """The task's BDDL goal, as LIBERO parsed it (a conjunction)."""
    return [list(s) for s in env.parsed_problem["goal_state"]]


def goal_status(env: Any, stages: Sequence[Sequence[str]], latched_stages: int = 0) -> GoalStatus:
    """Each goal predicate's truth, success = all true, progress = fraction true, or for staged tasks
    the fraction of stages completed.

    A stage counts if all its predicates hold now, or if it was reached in order earlier in the
    episode (``latched_stages``, kept by the session: e.g. a drawer opened, used, closed again).
    """
    goal = goal_predicates(env)
    results = [PredicateStatus(format_predicate(s), check(env, s)) for s in goal]
    success = all(r.satisfied for r in results)
    if not stages:
        progress = sum(r.satisfied for r in results) / len(results) if results else float(success)
        return GoalStatus(success=success, progress=progress, predicates=results)
    seen = {r.predicate for r in results}
    holding = 0
    for stage in stages:
        stage_results = evaluate(env, stage)
        for r in stage_results:
            if r.predicate not in seen:
                seen.add(r.predicate)
                results.append(r)
        holding += all(r.satisfied for r in stage_results)
    done = len(stages) if success else max(holding, latched_stages)
    return GoalStatus(success=success, progress=done / len(stages), predicates=results,
                      stages_completed=done, n_stages=len(stages))


def advance_latch(env: Any, stages: Sequence[Sequence[str]], latched: int) -> int:
    """How many stages have been reached in order, given that ``latched`` already were."""
    while latched < len(stages) and all(r.satisfied for r in evaluate(env, stages[latched])):
        latched += 1
    return latched
