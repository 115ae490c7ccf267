"""The end-of-plan check: only relations perception states plainly mark a finished subtask undone."""

from __future__ import annotations

import numpy as np

from agent.grounding import Region, Scene, SceneObject
from agent.scripted import SubtaskOutcome
from agent.verify import undone

TOP = "wooden_cabinet_1_top_region"


def scene(drawer: str, bowl_inside: str | None, stove: str = "on") -> Scene:
    bowl = SceneObject("akita_black_bowl_1", "akita_black_bowl", np.zeros(3), on=None, inside=bowl_inside)
    plate = SceneObject("plate_1", "plate", np.ones(3))
    return Scene({"akita_black_bowl_1": bowl, "plate_1": plate},
                 {TOP: Region(TOP, "wooden_cabinet_1", "drawer", "top", drawer)},
                 {TOP: drawer, "flat_stove_1": stove})


PLAN = [SubtaskOutcome("open", TOP, None, "open the top drawer", "bc_articulated", True),
        SubtaskOutcome("pick_place_in", "akita_black_bowl_1", TOP, "put the bowl in it", "bc_pickplace", True),
        SubtaskOutcome("turn_on", "flat_stove_1", None, "turn on the stove", "bc_articulated", True),
        SubtaskOutcome("pick_place_on", "plate_1", "flat_stove_1_cook_region", "plate on stove", "tamp", True)]


def test_nothing_is_undone_when_every_effect_still_shows():
    assert undone(PLAN, scene("open", TOP)) == []


def test_a_drawer_pushed_shut_and_an_object_knocked_out_are_undone_in_plan_order():
    got = undone(PLAN, scene("open", None, stove="off"))
    assert [k for k, _ in got] == [1, 2] and "no longer inside" in got[0][1] and "off again" in got[1][1]
    shut = undone(PLAN, scene("closed", TOP))
    assert [k for k, _ in shut] == [0]  # the drawer; its content is not judged through a shut drawer


def test_failed_subtasks_and_on_relations_are_never_redone():
    failed = [SubtaskOutcome(s.skill, s.obj, s.target, s.instruction, s.policy, False) for s in PLAN]
    assert undone(failed, scene("closed", None, stove="off")) == []
    assert undone(PLAN[3:], scene("open", TOP)) == []  # the plate's 'on' is not checked


def test_a_part_a_later_subtask_closed_again_is_not_reopened():
    """Open the drawer, put the bowl in, close it: the closed drawer is the plan's outcome, not an undoing."""
    plan = PLAN[:2] + [SubtaskOutcome("close", TOP, None, "close the drawer", "bc_articulated", True)]
    assert undone(plan, scene("closed", TOP)) == []
    assert [k for k, _ in undone(plan, scene("open", TOP))] == [2]  # pulled open again after it was closed
