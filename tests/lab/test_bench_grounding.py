"""The grounding benchmark's comparison rule (the benchmark itself runs real scenes: roboharness bench grounding)."""

from lab.bench.grounding import _goal_items, _matches
from sim.lh_suite import lh_tasks


def test_goal_items_come_from_the_stages():
    task = next(t for t in lh_tasks() if t.name == "lh05_drawer_ketchup")
    assert _goal_items(task, {}) == [("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region"),
                                     ("close", "wooden_cabinet_1_top_region", None),
                                     ("pick_place_on", "ketchup_1", "plate_1")]


def test_goal_zones_are_compared_under_the_names_the_agent_was_given():
    task = next(t for t in lh_tasks() if t.name == "lh10_swap_bowl_popcorn")
    names = {"kitchen_table_popcorn_init_region": "kitchen_table_zone_3",
             "kitchen_table_left_bowl_init_region": "kitchen_table_zone_1"}
    assert _goal_items(task, names)[:2] == [("pick_place_on", "akita_black_bowl_1", "kitchen_table_zone_3"),
                                            ("pick_place_on", "popcorn_1", "kitchen_table_zone_1")]


def test_a_wrong_object_or_target_does_not_count():
    goal = ("pick_place_on", "akita_black_bowl_2", "plate_1")
    assert _matches(goal, [("pick_place_on", "akita_black_bowl_2", "plate_1")])
    assert not _matches(goal, [("pick_place_on", "akita_black_bowl_1", "plate_1")])
    assert not _matches(goal, [("pick_place_on", "akita_black_bowl_2", "wooden_cabinet_1_top_side")])
    area = ("pick_place_on", "akita_black_bowl_1", "kitchen_table_plate_area")
    assert _matches(area, [("pick_place_on", "akita_black_bowl_1", "akita_black_bowl_2")])
