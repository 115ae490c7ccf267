"""A subtask names things of the kind its skill needs, checked against the scene before any policy acts."""

from __future__ import annotations

import pytest

from core.errors import InvalidInput
from sim.subtasks import Subtask, check_in_scene
from sim.types import SceneNames

# libero_goal's scene, as LiberoSession.scene_names() reports it (names only)
GOAL = SceneNames(("akita_black_bowl_1", "cream_cheese_1", "wine_bottle_1", "plate_1"),
                  ("wooden_cabinet_1", "flat_stove_1", "wine_rack_1"),
                  {"main_table_plate_region": "main_table", "wooden_cabinet_1_top_region": "wooden_cabinet_1",
                   "wooden_cabinet_1_middle_region": "wooden_cabinet_1", "flat_stove_1_cook_region": "flat_stove_1",
                   "wine_rack_1_top_region": "wine_rack_1"},
                  frozenset({"wooden_cabinet_1", "flat_stove_1"}))


@pytest.mark.parametrize("subtask", [
    Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"),
    Subtask("pick_place_on", "cream_cheese_1", "flat_stove_1_cook_region"),
    Subtask("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region"),
    Subtask("pick_place_on", "wine_bottle_1", "wine_rack_1_top_region"),
    Subtask("open", "wooden_cabinet_1_middle_region"),
    Subtask("turn_on", "flat_stove_1"),
])
def test_subtasks_of_the_right_kinds_pass(subtask):
    check_in_scene(subtask, GOAL)


@pytest.mark.parametrize("subtask,field,said", [
    # the misparse of a libero_spatial task: a drawer region as the object to move (once a KeyError)
    (Subtask("pick_place_on", "wooden_cabinet_1_top_region", "plate_1"), "obj", "a region"),
    (Subtask("pick_place_on", "wooden_cabinet_1", "plate_1"), "obj", "a fixture"),
    (Subtask("pick_place_on", "akita_black_bowl_1", "akita_black_bowl_1"), "target", "the object itself"),
    (Subtask("pick_place_on", "akita_black_bowl_1", "table_9"), "target", "not in this scene"),
    (Subtask("pick_place_in", "akita_black_bowl_1", "plate_1"), "target", "a movable object"),
    (Subtask("open", "plate_1"), "obj", "a movable object"),  # once an IndexError in LIBERO
    (Subtask("turn_on", "wine_rack_1"), "obj", "a fixture"),
])
def test_a_subtask_naming_the_wrong_kind_is_refused_naming_the_field(subtask, field, said):
    with pytest.raises(InvalidInput) as exc:
        check_in_scene(subtask, GOAL)
    assert exc.value.field == field and said in exc.value.message
    assert exc.value.details["choices"]
