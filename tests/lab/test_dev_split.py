"""Nothing that learns or is tuned touches the test split, proven from the plans themselves: the starts
the memory seed, the demonstrations, the card-row measurements, the capability matrix, the card-row
benchmarks and evolution's validation would run, and each one's guard refusing a test start."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from agent.outcomes import AgentConfig
from core.errors import InvalidInput
from core.split import LIBERO_INIT_STATES, sampled_seeds, start_split
from lab.bench.learned import LEARNED_POLICIES, cases_for
from lab.bench.policies import lh_row_seeds, row_seeds
from lab.bench.tamp import tamp_rows
from lab.bench.tamp_lh import lh_rows, refusal_rows
from lab.capability.plan import SEED0, Plan
from lab.dev_starts import DEMO_SEEDS, DEMO_STATES, demo_start, measure_start
from lab.eval.stream import DEMO_SEEDS as STREAM_DEMO_SEEDS
from lab.eval.stream import VALIDATION_SEEDS
from lab.seed import SEED_PLAN, planned_starts, run_seed_rollouts
from lab.train.dataset import _attempts
from lab.train.recipes import RECIPES
from sim.suites import LIBERO_SUITES
from tools.evolution.tools import SubtaskSpec, ValidationSpec

# any draw a spec's generator can give (rng.integers(2**31)): the plan must map every one into dev
DRAWS = (0, 1, 499, 500, 999, 1000, 1004, 123_456_789, 2**31 - 1)


def n_init(suite: str) -> int:
    return LIBERO_INIT_STATES if suite in LIBERO_SUITES else 0


def test_the_memory_seed_plan_starts_from_dev_only() -> None:
    for inits in ((0, 1, 2), (0,)):  # `roboharness memory seed` and its --quick
        starts = planned_starts(SEED_PLAN, inits, seed=0)
        assert starts and {start_split(s, i) for s, i in starts} == {"dev"}
    stream = planned_starts(SEED_PLAN[:1], (0, 1, 2), 0) + [(s, None) for s in STREAM_DEMO_SEEDS]
    assert {start_split(s, i) for s, i in stream} == {"dev"}


def test_memory_seeding_refuses_a_test_start_before_running_anything() -> None:
    class NoStore:
        def __getattr__(self, name: str) -> object:
            raise AssertionError(f"the store was used ({name}) before the starts were checked")

    with pytest.raises(InvalidInput, match="memory seeding may use dev-split starts only"):
        run_seed_rollouts(NoStore(), plan=SEED_PLAN, seed=1000)
    with pytest.raises(InvalidInput, match="init state 30"):
        run_seed_rollouts(NoStore(), plan=SEED_PLAN[:1], init_states=(30,))


def test_every_recipes_demonstrations_start_from_dev_only() -> None:
    specs = [s for r in RECIPES.values() for s in (*r.specs, *r.tiny_specs)]
    assert len(specs) > 20
    for spec in specs:
        for attempt in _attempts(max(spec.n, 1)):
            for draw in DRAWS:
                st = demo_start(attempt, draw, n_init(spec.suite))
                assert start_split(st["seed"], st["init_state"]) == "dev", (spec.key, attempt, draw, st)


def test_card_rows_are_measured_on_dev_starts_the_demos_never_start_from() -> None:
    for name in LEARNED_POLICIES:
        cases = cases_for(name)
        assert cases
        for case in cases:
            for i in range(case.n or 10):
                st = measure_start(i, n_init(case.spec.suite))
                assert start_split(st["seed"], st["init_state"]) == "dev", (name, case.spec.key, i)
                if st["init_state"] is not None:
                    assert st["init_state"] not in DEMO_STATES
                else:
                    assert st["seed"] not in DEMO_SEEDS
    with pytest.raises(InvalidInput, match="dev-split starts only"):
        measure_start(500, 0)  # seed 1000: the first test seed


def test_the_capability_matrix_runs_on_dev_starts() -> None:
    plan = Plan(("tamp",))
    starts = [measure_start(i, LIBERO_INIT_STATES, SEED0) for i in range(plan.seeds)]
    assert {start_split(st["seed"], st["init_state"]) for st in starts} == {"dev"}
    assert {st["init_state"] for st in starts} == {20, 21, 22, 23, 24}


def test_the_card_row_benchmarks_run_on_dev_and_refuse_test() -> None:
    for quick in (False, True):
        assert {start_split(s, s) for s in row_seeds(quick)} == {"dev"}  # LIBERO states used as seeds
        assert {start_split(s, None) for s in lh_row_seeds(quick)} == {"dev"}
    with pytest.raises(InvalidInput, match="init state 25"):
        tamp_rows(None, range(20, 30))  # refused before the session is touched
    with pytest.raises(InvalidInput, match="seed 1000"):
        lh_rows(range(999, 1001))
    with pytest.raises(InvalidInput, match="seed 1000"):
        refusal_rows(range(1000, 1002))


def test_evolution_validates_on_dev_seeds_only() -> None:
    assert {start_split(s, None) for s in AgentConfig().validation_seeds + VALIDATION_SEEDS} == {"dev"}
    # the paired seeds are the server's own (tools/evolution/tools.py: the first dev-split seeds, as many
    # as ROBOHARNESS_VALIDATION_EPISODES says); a client cannot name any
    for n in (1, 2, 20):
        assert {start_split(s, None) for s in sampled_seeds("dev", n)} == {"dev"}
    with pytest.raises(ValidationError, match="the harness's own"):
        ValidationSpec(suite="roboharness_lh", task="lh09_side_center_bowls", policy="tamp",
                       subtask=SubtaskSpec(skill="pick_place_on", obj="akita_black_bowl_2", target="plate_1"),
                       seeds=[998, 1000])
