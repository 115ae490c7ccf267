"""The expert's task plan from a LIBERO goal: implicit opens, closes after fills, a stack's base first."""

from __future__ import annotations

from lab.expert.plan import SceneModel, goal_subtasks

DRAWER = "white_cabinet_1_bottom_region"
SCENE = SceneModel(objects=frozenset({"akita_black_bowl_1", "akita_black_bowl_2", "butter_1"}),
                   opener={DRAWER: DRAWER, "microwave_1_heating_region": "microwave_1"}, open_now=frozenset())


def steps(goal, scene=SCENE):
    return [(s.skill, s.obj, s.target) for s in goal_subtasks(goal, scene)]


def test_a_closed_drawer_is_opened_before_something_goes_in_and_closed_after():
    goal = [["close", DRAWER], ["in", "akita_black_bowl_1", DRAWER]]
    assert steps(goal) == [("open", DRAWER, None), ("pick_place_in", "akita_black_bowl_1", DRAWER),
                           ("close", DRAWER, None)]


def test_an_open_container_is_not_opened_again():
    scene = SceneModel(SCENE.objects, SCENE.opener, frozenset({"microwave_1"}))
    goal = [["in", "butter_1", "microwave_1_heating_region"], ["close", "microwave_1"]]
    assert steps(goal, scene) == [("pick_place_in", "butter_1", "microwave_1_heating_region"),
                                  ("close", "microwave_1", None)]


def test_the_base_of_a_stack_is_placed_before_what_goes_on_it():
    goal = [
        ["on", "akita_black_bowl_1", "akita_black_bowl_2"],
        ["in", "akita_black_bowl_2", "wooden_tray_1_contain_region"],
    ]
    assert steps(goal) == [("pick_place_in", "akita_black_bowl_2", "wooden_tray_1_contain_region"),
                           ("pick_place_on", "akita_black_bowl_1", "akita_black_bowl_2")]


def test_independent_predicates_keep_the_goals_order():
    goal = [["turnon", "flat_stove_1"], ["on", "butter_1", "flat_stove_1_cook_region"]]
    assert steps(goal) == [("turn_on", "flat_stove_1", None), ("pick_place_on", "butter_1", "flat_stove_1_cook_region")]
