"""The learned policies' benchmark cases and stored measurements (no simulator)."""

from __future__ import annotations

from collections import Counter

import pytest

from core.paths import WEIGHTS_DIR
from lab.bench.learned import (
    LEARNED_POLICIES,
    _factory,
    cases_for,
    in_distribution,
    main,
    select_cases,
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


def test_weights_option_loads_that_file_and_is_never_stored(tmp_path) -> None:
    import shutil

    other = tmp_path / "retrained.pt"
    shutil.copy(WEIGHTS_DIR / "bc_pickplace.pt", other)
    policy = _factory("bc_pickplace", other)()
    assert policy.name == "bc_pickplace" and policy.weights_path == other
    assert _factory("bc_pickplace")().weights_path == WEIGHTS_DIR / "bc_pickplace.pt"
    for argv in (["--policy", "bc_pickplace", "--weights", str(other), "--store"],  # would overwrite shipped rows
                 ["--weights", str(other)],  # which policy's file?
                 ["--policy", "bc_pickplace", "--weights", str(tmp_path / "missing.pt")]):
        with pytest.raises(SystemExit):
            main(argv)


def test_case_filter_keeps_the_named_specs() -> None:
    cases = in_distribution("bc_pickplace")
    assert select_cases(cases, None) == cases
    kept = select_cases(cases, ["akita_black_bowl_1->plate_1@libero_goal", "cookies_1->wooden_tray"])
    assert [c.spec.key for c in kept] == [
        "pick_place_on:akita_black_bowl_1->plate_1@libero_goal/put_the_bowl_on_the_plate",
        "pick_place_in:cookies_1->wooden_tray_1_contain_region@roboharness_lh/lh08_tray_collect"]


def test_a_named_start_is_measured_as_its_own_skill() -> None:
    from lab.bench.learned import _per_skill_episodes
    from lab.train.dataset import DemoSpec
    from sim.subtasks import Subtask

    def drawer(level: str, variant: str = "") -> DemoSpec:
        return DemoSpec("libero_goal", "put_the_bowl_on_the_plate",
                        Subtask("open", f"wooden_cabinet_1_{level}_region"), 0, variant=variant)

    before = (drawer("top"), drawer("middle"))
    after = (*before, drawer("top", "partly_open"), drawer("middle", "partly_open"))
    n_before, n_after = _per_skill_episodes(before, 10), _per_skill_episodes(after, 10)
    assert all(n_after[s.key] == n_before[s.key] == 5 for s in before)  # the open-from-closed rows keep 5 each
    assert n_after[after[2].key] == n_after[after[3].key] == 5


def test_card_figures_are_kinds_per_scene_summed_over_cases_and_starts():
    from lab.bench.learned import card_statistics

    def row(scene, skill, obj, target, n, ok, condition="default", distribution="in_distribution"):
        return {"scene": scene, "skill": skill, "object": obj, "target": target, "episodes": n, "successes": ok,
                "condition": condition, "distribution": distribution}

    stats = card_statistics(
        [
            row(
                "roboharness_lh/lh01_drawer_bowls",
                "pick_place_in",
                "akita_black_bowl_3",
                "wooden_cabinet_1_top_region",
                5,
                5,
            ),
            row(
                "roboharness_lh/lh05_drawer_ketchup",
                "pick_place_in",
                "akita_black_bowl_1",
                "wooden_cabinet_1_top_region",
                5,
                4,
            ),
            row(
                "roboharness_lh/lh05_drawer_ketchup",
                "close",
                "wooden_cabinet_1_top_region",
                None,
                5,
                5,
                "default+arm_start",
            ),
            row(
                "roboharness_lh/lh01_drawer_bowls",
                "open",
                "wooden_cabinet_1_top_region",
                None,
                5,
                3,
                "default+partly_open",
            ),
            row("libero_goal/put_the_bowl_on_the_plate", "pick_place_on", "akita_black_bowl_1", "plate_1", 5, 5),
            row(
                "libero_goal/put_the_bowl_on_the_plate",
                "open",
                "wooden_cabinet_1_middle_region",
                None,
                5,
                0,
                distribution="unseen_skill",
            ),
            row(
                "libero_goal/put_the_bowl_on_the_plate",
                "pick_place_on",
                "akita_black_bowl_1",
                "plate_1",
                5,
                1,
                "robot_init@0.5",
            ),
        ]
    )
    rows = {(r["scene"], r["skill"], r["object"], r.get("target")): (r["successes"], r["attempts"])
            for r in stats["per_subtask"]}
    assert rows == {("roboharness_lh", "pick_place_in", "akita_black_bowl", "wooden_cabinet_top_region"): (9, 10),
                    ("roboharness_lh", "close", "wooden_cabinet_top_region", None): (5, 5),
                    ("libero_goal", "pick_place_on", "akita_black_bowl", "plate"): (5, 5),
                    ("libero_goal", "open", "wooden_cabinet_middle_region", None): (0, 5)}
    assert stats["per_skill"]["open_partly_open@roboharness_lh"] == {"attempts": 5, "successes": 3, "success_rate": 0.6}
    assert "open" not in stats["per_skill"]  # outside its data: a row, not a skill figure
