"""The language benchmark: its play-out of a plan and its goal check, and its quick run (all 140 tasks and
every paraphrase in the committed scene descriptions, one task in a live scene)."""

import pytest

from lab.bench.language import (
    SNAPSHOT,
    EndState,
    Goal,
    check_paraphrase,
    holds,
    load_snapshot,
    play,
    write_snapshot,
)
from lab.bench.scene_cache import SUITES, all_tasks, first_dev_start

DESC = {
    "objects": [{"name": "akita_black_bowl_1", "position": [0.0, -0.2, 0.9]},
                {"name": "akita_black_bowl_2", "position": [0.0, 0.2, 0.9]},
                {"name": "plate_1", "position": [-0.18, 0.16, 0.9]},
                {"name": "butter_1", "position": [0.1, 0.0, 0.9], "inside": "wooden_cabinet_1_top_region"}],
    "regions": [{"name": "wooden_cabinet_1_top_region", "owner": "wooden_cabinet_1", "position": [0.0, -0.3, 1.0]}],
    "articulated": {"wooden_cabinet_1_top_region": "closed", "flat_stove_1": "on"},
    "table": {"name": "kitchen_table", "position": [0.0, 0.0, 0.9]},
}
AREA = Goal((("on", "akita_black_bowl_1", "kitchen_table_plate_area"),),
            zones={"kitchen_table_plate_area": (-0.23, 0.11, -0.13, 0.21)})


def test_a_stacked_bowl_ends_where_the_bowl_under_it_ends():
    plan = [("pick_place_on", "akita_black_bowl_2", "plate_1"), ("pick_place_on", "akita_black_bowl_1",
                                                                  "akita_black_bowl_2")]
    end = play(plan, DESC)
    assert holds(AREA.predicates[0], end, AREA, DESC)  # over the plate area, on the bowl on the plate
    assert not holds(AREA.predicates[0], play([], DESC), AREA, DESC)


def test_a_goal_zone_is_found_under_the_name_the_tools_show_it_by():
    """The task file names a zone after what the goal puts there; the description shows it by its neutral
    name (sim/regions.py) at its own site, which can lie away from the table's origin plus the file's ranges
    (the study table's zones lie 0.2 m off): the check must find the zone's site by its shown name."""
    desc = {**DESC, "regions": [*DESC["regions"], {"name": "kitchen_table_zone_2", "owner": "",
                                                   "position": [-0.38, 0.16, 0.87]}]}
    goal = Goal((("on", "butter_1", "kitchen_table_caddy_right_region"),),
                zones={"kitchen_table_caddy_right_region": (-0.23, 0.11, -0.13, 0.21)},
                public={"kitchen_table_caddy_right_region": "kitchen_table_zone_2"})
    placed = play([("pick_place_on", "butter_1", "kitchen_table_zone_2")], desc)
    assert holds(goal.predicates[0], placed, goal, desc)
    beside = play([("pick_place_on", "butter_1", "plate_1")], desc)  # the plate: where the file's ranges
    assert not holds(goal.predicates[0], beside, goal, desc)        # about the origin would put the zone


def test_parts_keep_their_perceived_state_unless_the_plan_changes_it():
    end = play([("close", "wooden_cabinet_1_top_region", None)], DESC)
    goal = Goal((("close", "wooden_cabinet_1_top_region"), ("turnon", "flat_stove_1"),
                 ("in", "butter_1", "wooden_cabinet_1_top_region")))
    assert all(holds(p, end, goal, DESC) for p in goal.predicates)  # the stove was on, the butter in
    assert not holds(("open", "wooden_cabinet_1_top_region"), end, goal, DESC)


def test_end_states_compare_what_rests_where_and_the_parts():
    a = play([("pick_place_on", "akita_black_bowl_1", "plate_1"), ("turn_on", "flat_stove_1", None)], DESC)
    b = play([("turn_on", "flat_stove_1", None), ("pick_place_on", "akita_black_bowl_1", "plate_1")], DESC)
    assert isinstance(a, EndState) and a.key() == b.key()
    assert a.key() != play([("pick_place_on", "akita_black_bowl_2", "plate_1")], DESC).key()


ORIGINAL = "put the black bowl on the right on the plate"


@pytest.mark.parametrize("text,verdict,why", [
    ("place the black bowl on the right onto the plate, please", "same", ""),
    ("put the bowl on the right on the plate", "same", ""),
    ("put the left bowl on the plate", "wrong", "end state differs"),
    ("put the black bowl on the right on the spaceship", "refused", "ParseError: unknown word 'spaceship'"),
    ("put the bowl on the plate", "refused", "GroundingError: 'the bowl' matches 2 objects"),
])
def test_a_paraphrase_is_same_refused_or_wrong_against_its_originals_end_state(text, verdict, why):
    got, plan, reason = check_paraphrase(text, ORIGINAL, DESC)
    assert got == verdict and reason.startswith(why)
    assert (plan != "") == (verdict != "refused")  # a wrong plan is shown, a refusal has none


def test_the_committed_snapshot_describes_every_task_at_its_first_dev_start():
    scenes = load_snapshot()
    tasks = all_tasks(SUITES)
    assert set(scenes) == {(t.suite, t.name) for t in tasks} and len(tasks) == 140
    for t in tasks:
        e = scenes[(t.suite, t.name)]
        assert e["instruction"] == t.instruction and e["start"] == first_dev_start(t)
        assert e["description"]["objects"] and "table" in e["description"]


def test_a_snapshot_written_twice_is_the_same_bytes_and_reads_back(tmp_path):
    scenes = {k: v for k, v in list(load_snapshot().items())[:3]}
    a, b = write_snapshot(scenes, tmp_path / "a.json.gz"), write_snapshot(scenes, tmp_path / "b.json.gz")
    assert a.read_bytes() == b.read_bytes()  # no time stamp: regenerating an unchanged cache changes nothing
    assert load_snapshot(a) == scenes and SNAPSHOT.exists()


@pytest.mark.sim
def test_quick_run_every_task_right_paraphrases_same_or_refused_and_the_live_scene_agrees():
    from lab.bench.language import run

    report = run(quick=True)
    f = report.figures
    assert f["tasks_right"] == f["tasks"] == 140
    assert f["paraphrases_test_wrong"] == 0 and f["paraphrases_dev_wrong"] == 0
    assert f["paraphrases_test_same_rate"] >= 0.95
    assert f["live_check_agrees"]
    assert f["seconds"] < 60
