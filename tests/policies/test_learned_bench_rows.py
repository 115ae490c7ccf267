"""The learned policies' benchmark cases and stored measurements (no simulator)."""

from __future__ import annotations

from collections import Counter

import pytest

from policies.learned.bench_rows import (
    LEARNED_POLICIES,
    cases_for,
    in_distribution,
    shipped_rows,
    trained_specs,
)


@pytest.mark.parametrize("name", LEARNED_POLICIES)
def test_every_trained_skill_gets_at_least_ten_in_distribution_episodes(name: str) -> None:
    per_skill: Counter[str] = Counter()
    for case in in_distribution(name):
        per_skill[case.spec.subtask.skill] += case.n or 0
    assert per_skill and all(v >= 10 for v in per_skill.values()), per_skill
    assert {s.subtask.skill for s in trained_specs(name)} == set(per_skill)


def test_cases_cover_outside_the_training_distribution() -> None:
    labels = {c.label for c in cases_for("bc_articulated")}
    assert {"in_distribution", "unseen_scene", "unseen_object", "perturbed_start"} <= labels
    assert all(c.condition == "robot_init" for c in cases_for("bc_pickplace") if c.label == "perturbed_start")


def test_stored_rows_are_measurements_of_the_shipped_policies() -> None:
    rows = shipped_rows()
    assert {r["policy"] for r in rows} == set(LEARNED_POLICIES)
    for r in rows:
        assert 0 <= r["successes"] <= r["episodes"] and r["success_rate"] == r["successes"] / r["episodes"]
        assert len(r["seeds"]) == r["episodes"]
