"""The TAMP symbolic layer on crafted perceptions: problems from perceived poses, plans from
pyperplan, and refusals (OutOfCompetence, with the planner's reason) outside its competence."""

from __future__ import annotations

import os

import numpy as np
import pytest

from core.errors import InvalidInput, OutOfCompetence
from policies.tamp import TampPolicy
from policies.tamp.knowledge import default_object_table, load_object_table
from policies.tamp.planner import plan
from policies.tamp.problem import build_scene, goal_for, problem_pddl
from sim.subtasks import Subtask
from sim.types import ROBOT_STATE_DIM, ObjectPose, Observation

YAW_PI = np.array([0.0, 0.0, 1.0, 0.0])
IDENT = np.array([0.0, 0.0, 0.0, 1.0])


def pose(name: str, x: float, y: float, z: float, q: np.ndarray = IDENT) -> ObjectPose:
    return ObjectPose(name, np.array([x, y, z]), q)


def kitchen(**moved: tuple[float, float, float]) -> dict[str, ObjectPose]:
    """A libero_goal-like scene as perception reports it (positions as measured there)."""
    at = {
        "akita_black_bowl_1": (-0.091, -0.002, 0.898),
        "plate_1": (0.063, -0.008, 0.902),
        "cream_cheese_1": (-0.063, 0.119, 0.909),
        "wine_bottle_1": (-0.214, -0.047, 0.899),
    } | moved
    scene = {n: pose(n, *p, YAW_PI if n == "cream_cheese_1" else IDENT) for n, p in at.items()}
    scene["wooden_cabinet_1"] = pose("wooden_cabinet_1", 0.04, -0.234, 0.905, YAW_PI)
    scene["flat_stove_1"] = pose("flat_stove_1", -0.404, 0.202, 0.905)
    scene["wine_rack_1"] = pose("wine_rack_1", -0.267, -0.251, 0.92, YAW_PI)
    return scene


CLOSED = {"wooden_cabinet_1_top_level": 0.0, "wooden_cabinet_1_middle_level": 0.0,
          "wooden_cabinet_1_bottom_level": 0.0, "flat_stove_1_button": 0.0}


def observe(perception: dict[str, ObjectPose], articulation: dict[str, float] | None = None) -> Observation:
    state = np.zeros(ROBOT_STATE_DIM)
    state[7:10] = [-0.208, 0.0, 1.173]
    state[14:16] = [0.039, -0.039]  # open hand
    return Observation(step=0, robot_state=state, perception=perception,
                       articulation=dict(CLOSED if articulation is None else articulation))


def steps(subtask: Subtask, obs: Observation) -> list[str]:
    return [str(s) for s in TampPolicy().plan_for(subtask, obs).plan]


def test_pythonhashseed_is_fixed_for_reproducible_plans() -> None:
    assert os.environ.get("PYTHONHASHSEED") == "0", "run the tests with PYTHONHASHSEED=0 (plans vary with it)"


def test_bowl_on_plate_plans_pick_then_stack() -> None:
    got = steps(Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), observe(kitchen()))
    assert got == ["(pick akita_black_bowl_1 main_table_table)", "(stack akita_black_bowl_1 plate_1)"]


def test_bowl_on_stove_plans_place_on_the_cook_region() -> None:
    got = steps(Subtask("pick_place_on", "akita_black_bowl_1", "flat_stove_1_cook_region"), observe(kitchen()))
    assert got == ["(pick akita_black_bowl_1 main_table_table)",
                   "(place-on akita_black_bowl_1 flat_stove_1_cook_region)"]


def test_a_perceived_object_on_the_target_is_moved_away_first() -> None:
    # Perception puts the cream cheese on the plate: the plate is not clear, so the plan clears it.
    scene = kitchen(cream_cheese_1=(0.065, -0.006, 0.925))
    got = steps(Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), observe(scene))
    assert got[0] == "(pick cream_cheese_1 plate_1)"
    assert got[-1] == "(stack akita_black_bowl_1 plate_1)"
    assert len(got) == 4


def test_relations_come_from_the_perceived_poses_not_names() -> None:
    table = default_object_table()
    scene = build_scene(kitchen(cream_cheese_1=(-0.09, 0.0, 0.91)), CLOSED, None, table)
    assert ("on", "cream_cheese_1", "akita_black_bowl_1") in scene.facts
    assert ("clear", "akita_black_bowl_1") not in scene.facts
    assert ("handempty",) in scene.facts
    assert "wine_bottle_1" in scene.unknown


def test_cream_cheese_into_the_bowl_is_a_stack() -> None:
    got = steps(Subtask("pick_place_on", "cream_cheese_1", "akita_black_bowl_1"), observe(kitchen()))
    assert got == ["(pick cream_cheese_1 main_table_table)", "(stack cream_cheese_1 akita_black_bowl_1)"]


def test_place_in_an_open_drawer_is_planned() -> None:
    art = dict(CLOSED, wooden_cabinet_1_top_level=-0.155)
    got = steps(Subtask("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region"), observe(kitchen(), art))
    assert got == ["(pick akita_black_bowl_1 main_table_table)",
                   "(place-in akita_black_bowl_1 wooden_cabinet_1_top_region)"]


def test_place_in_a_closed_drawer_has_no_plan_and_says_why() -> None:
    with pytest.raises(OutOfCompetence) as err:
        TampPolicy().check(Subtask("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region"),
                           observe(kitchen()))
    assert "no plan" in err.value.message
    assert "is-open wooden_cabinet_1_top_region" in err.value.message
    assert err.value.details["reason"] == "no_plan"


def test_opening_a_drawer_has_no_plan_the_domain_has_no_such_action() -> None:
    with pytest.raises(OutOfCompetence) as err:
        TampPolicy().check(Subtask("open", "wooden_cabinet_1_middle_region"), observe(kitchen()))
    assert "no action of the domain achieves (is-open wooden_cabinet_1_middle_region)" in err.value.message


@pytest.mark.parametrize("skill,obj", [("turn_on", "flat_stove_1"), ("turn_off", "flat_stove_1"),
                                       ("close", "microwave_1")])
def test_articulated_skills_other_than_pushing_a_drawer_shut_are_refused_before_acting(skill: str, obj: str) -> None:
    with pytest.raises(OutOfCompetence) as err:
        TampPolicy().check(Subtask(skill, obj), observe(kitchen()))
    assert "no action that opens anything, turns a knob or closes a door" in err.value.message
    assert err.value.details["reason"] == "inexpressible_goal"


def test_an_open_drawer_of_a_modelled_cabinet_is_pushed_shut() -> None:
    out = dict(CLOSED) | {"wooden_cabinet_1_top_level": -0.15}
    assert steps(Subtask("close", "wooden_cabinet_1_top_region"), observe(kitchen(), out)) == [
        "(push-shut wooden_cabinet_1_top_region)"]
    # half out: not open by the model (open past 14 cm), still not shut: pushed all the same
    half = dict(CLOSED) | {"wooden_cabinet_1_middle_level": -0.07}
    assert steps(Subtask("close", "wooden_cabinet_1_middle_region"), observe(kitchen(), half)) == [
        "(push-shut wooden_cabinet_1_middle_region)"]


def test_a_drawer_of_a_fixture_outside_the_set_is_an_unknown_target() -> None:
    """Whether its front can be pushed depends on the fixture's model: the refusal says the fixture is outside
    the set (the agent's domain extension then proposes it), not that closing is inexpressible."""
    scene = kitchen() | {"white_cabinet_1": pose("white_cabinet_1", 0.0, 0.3, 0.905)}
    with pytest.raises(OutOfCompetence) as err:
        TampPolicy().check(Subtask("close", "white_cabinet_1_bottom_region"), observe(scene))
    assert err.value.details["reason"] == "unknown_target"
    assert "of the TAMP object set" in err.value.message


def test_a_shut_drawer_has_nothing_to_push() -> None:
    with pytest.raises(OutOfCompetence) as err:
        TampPolicy().check(Subtask("close", "wooden_cabinet_1_top_region"), observe(kitchen()))
    assert err.value.details["reason"] == "goal_holds_in_model"


def test_the_handle_is_placed_by_the_fixtures_pose_the_slide_and_the_model() -> None:
    """libero_goal's cabinet (turned a half, opening toward +y): LIBERO's top handle bar is at
    (0.042, -0.132, 1.089) closed and 16 cm further +y pulled out (measured from its geoms)."""
    from policies.tamp.drawers import handle_point
    from policies.tamp.knowledge import default_object_table
    from policies.tamp.problem import build_scene

    table = default_object_table()
    for value, y in ((0.0, -0.132), (-0.16, 0.028)):
        scene = build_scene(kitchen(), dict(CLOSED) | {"wooden_cabinet_1_top_level": value}, None, table)
        handle, along = handle_point(scene.regions["wooden_cabinet_1_top_region"],
                                     table.fixtures["wooden_cabinet"].body)
        assert np.allclose(handle, [0.042, y, 1.089], atol=0.01), handle
        assert np.allclose(along, [0.0, -1.0, 0.0], atol=1e-6)  # it closes toward the cabinet


def test_an_object_outside_the_known_set_is_refused() -> None:
    with pytest.raises(OutOfCompetence) as err:
        TampPolicy().check(Subtask("pick_place_on", "wine_bottle_1", "wooden_cabinet_1_top_side"), observe(kitchen()))
    assert "no grasp model for 'wine_bottle_1'" in err.value.message
    assert err.value.details["reason"] == "unknown_object"


def test_a_target_outside_the_known_set_is_refused() -> None:
    scene = kitchen() | {"basket_1": pose("basket_1", 0.1, 0.2, 0.9)}
    with pytest.raises(OutOfCompetence) as err:
        TampPolicy().check(Subtask("pick_place_on", "akita_black_bowl_1", "basket_1_contain_region"), observe(scene))
    assert err.value.details["reason"] == "unknown_target"


def test_extending_the_object_table_extends_the_competence(tmp_path) -> None:
    text = default_object_table().model_dump(mode="json")
    text["objects"]["wine_bottle"] = dict(text["objects"]["cream_cheese"], description="wine bottle")
    import yaml

    path = tmp_path / "objects.yaml"
    path.write_text(yaml.safe_dump(text))
    policy = TampPolicy(objects_file=path)
    got = [str(s) for s in policy.plan_for(Subtask("pick_place_on", "wine_bottle_1", "wooden_cabinet_1_top_side"),
                                           observe(kitchen())).plan]
    assert got[-1] == "(place-on wine_bottle_1 wooden_cabinet_1_top_side)"


def test_a_bad_object_table_names_the_field(tmp_path) -> None:
    path = tmp_path / "objects.yaml"
    path.write_text(
        "version: 1\nobjects:\n  bowl:\n    grasp: {offset: [0, 0]}\n    place: {rest_height: 0}\nfixtures: {}\n"
    )
    with pytest.raises(InvalidInput) as err:
        load_object_table(path)
    assert err.value.field.startswith("objects.bowl.grasp.offset")
    assert str(path) in err.value.message


def test_planner_output_is_deterministic_across_calls() -> None:
    obs = observe(kitchen(cream_cheese_1=(0.065, -0.006, 0.925)))
    st = Subtask("pick_place_on", "akita_black_bowl_1", "plate_1")
    assert steps(st, obs) == steps(st, obs)


def test_something_resting_on_an_unknown_object_plans_without_naming_it() -> None:
    """lh08: the cream cheese landed on the alphabet soup (not in the set). The problem may not name the soup
    (pyperplan: 'referenced in problem definition - but not defined'); the cream cheese can still be picked."""
    perc = kitchen(cream_cheese_1=(-0.2, 0.1, 0.975))
    perc["alphabet_soup_1"] = pose("alphabet_soup_1", -0.2, 0.1, 0.93)
    table = default_object_table()
    scene = build_scene(perc, CLOSED, None, table)
    assert not any("alphabet_soup_1" in f for f in scene.facts)
    result = plan(problem_pddl(scene, goal_for(Subtask("pick_place_on", "cream_cheese_1", "plate_1"), scene)))
    assert str(result[-1]) == "(stack cream_cheese_1 plate_1)"


def test_a_ten_object_problem_plans_quickly() -> None:
    # Ten bowls stacked in two towers; goal: the bottom bowl of one tower onto the plate.
    table = default_object_table()
    perc = {"plate_1": pose("plate_1", 0.06, 0.0, 0.902)}
    for i in range(5):
        perc[f"akita_black_bowl_{i + 1}"] = pose(f"akita_black_bowl_{i + 1}", -0.1, -0.1, 0.898 + 0.03 * i)
        perc[f"akita_black_bowl_{i + 6}"] = pose(f"akita_black_bowl_{i + 6}", -0.1, 0.15, 0.898 + 0.03 * i)
    scene = build_scene(perc, {}, None, table)
    goal = goal_for(Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), scene)
    import time

    t0 = time.monotonic()
    result = plan(problem_pddl(scene, goal))
    assert time.monotonic() - t0 < 5.0
    assert str(result[-1]) == "(stack akita_black_bowl_1 plate_1)"


def test_an_object_in_a_half_shut_drawer_names_the_drawer_as_what_blocks_the_plan() -> None:
    """lh06: a learned policy's failed try pushed the open drawer half shut over the bowl in it. The
    refusal must name the drawer's state (which another policy can change), not the target."""
    half_shut = dict(CLOSED, wooden_cabinet_1_top_level=-0.08)
    centre = (
        build_scene(kitchen(), half_shut, None, default_object_table()).regions["wooden_cabinet_1_top_region"].centre
    )
    obs = observe(kitchen(akita_black_bowl_1=(float(centre[0]), float(centre[1]), float(centre[2]) + 0.01)), half_shut)
    with pytest.raises(OutOfCompetence) as err:
        TampPolicy().check(Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), obs)
    assert "it needs (is-open wooden_cabinet_1_top_region)" in err.value.message
    assert err.value.details["blocked_by"] == [["is-open", "wooden_cabinet_1_top_region"]]
    assert "surface plate_1" not in err.value.message


def test_putting_into_a_closed_drawer_lists_its_state_as_the_blocker() -> None:
    with pytest.raises(OutOfCompetence) as err:
        TampPolicy().check(Subtask("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region"),
                           observe(kitchen()))
    assert err.value.details["blocked_by"] == [["is-open", "wooden_cabinet_1_top_region"]]


def _pan_scene(**at: tuple[float, float, float]) -> dict[str, ObjectPose]:
    """lh02 as perceived: the pan (basin floor 1.3 cm above its origin) and what lies in or beside it."""
    scene = {n: pose(n, *p) for n, p in at.items()}
    scene["chefmate_8_frypan_1"] = pose("chefmate_8_frypan_1", -0.10, 0.05, 0.90)
    scene["flat_stove_1"] = pose("flat_stove_1", -0.404, 0.202, 0.905)
    return scene


def test_loading_a_pan_moves_what_lies_at_its_centre_to_one_spot_to_make_room() -> None:
    """Butter set at the pan's centre takes up both spots: the pudding fits only once the butter is moved
    to one side, and the butter must still lie in the pan after (LIBERO's On wants both within 3 cm)."""
    obs = observe(_pan_scene(butter_1=(-0.10, 0.05, 0.922), chocolate_pudding_1=(0.05, -0.15, 0.908)))
    got = steps(Subtask("pick_place_on", "chocolate_pudding_1", "chefmate_8_frypan_1"), obs)
    assert got[0].startswith("(unload-2 butter_1 chefmate_8_frypan_1")
    assert got[1].startswith("(load butter_1 chefmate_8_frypan_1 chefmate_8_frypan_1__spot")
    assert got[2:4] == ["(pick chocolate_pudding_1 main_table_table)",
                        f"(load chocolate_pudding_1 chefmate_8_frypan_1 {got[1].split()[-1][:-2]}"
                        f"{1 - int(got[1].split()[-1][-2])})"]


def test_loading_a_pan_with_a_free_spot_leaves_its_content_alone() -> None:
    obs = observe(_pan_scene(butter_1=(-0.10, 0.027, 0.922), chocolate_pudding_1=(0.05, -0.15, 0.908)))
    assert steps(Subtask("pick_place_on", "chocolate_pudding_1", "chefmate_8_frypan_1"), obs) == [
        "(pick chocolate_pudding_1 main_table_table)",
        "(load chocolate_pudding_1 chefmate_8_frypan_1 chefmate_8_frypan_1__spot1)"]


def test_a_pan_whose_spots_an_unknown_object_takes_up_has_no_room() -> None:
    obs = observe(_pan_scene(ketchup_1=(-0.10, 0.05, 0.93), chocolate_pudding_1=(0.05, -0.15, 0.908)))
    with pytest.raises(OutOfCompetence):
        steps(Subtask("pick_place_on", "chocolate_pudding_1", "chefmate_8_frypan_1"), obs)


def test_what_lies_on_a_content_rests_on_it_not_on_the_carrier() -> None:
    """lh02 after bc_pickplace's failed tries: the pudding lies on the butter, near the pan's centre. It
    rests on the butter (the support right below it), so the pudding is not yet in the pan."""
    obs = observe(_pan_scene(butter_1=(-0.10, 0.05, 0.922), chocolate_pudding_1=(-0.095, 0.052, 0.944)))
    got = steps(Subtask("pick_place_on", "chocolate_pudding_1", "chefmate_8_frypan_1"), obs)
    assert got[0] == "(pick chocolate_pudding_1 butter_1)"
    assert got[-1].startswith("(load chocolate_pudding_1 chefmate_8_frypan_1")
    assert any(g.startswith("(load butter_1") for g in got)


def test_a_goal_that_holds_in_the_planners_model_is_planned_again_from_where_the_object_is() -> None:
    """The runner asks a policy only while the simulator's predicate does not hold: a bowl the perceived
    scene puts on the plate (TAMP's plate reaches 6 cm from its centre, LIBERO's On 3 cm) is picked and set
    down again, not refused as done."""
    scene = kitchen(akita_black_bowl_1=(0.103, -0.008, 0.925))  # resting on the plate, 4 cm off its centre
    planned = TampPolicy().plan_for(Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), observe(scene))
    assert [str(s) for s in planned.plan] == ["(pick akita_black_bowl_1 main_table_table)",
                                              "(stack akita_black_bowl_1 plate_1)"]
    assert planned.again


def test_a_goal_that_holds_in_the_model_with_something_else_in_hand_is_refused_before_acting() -> None:
    """With another object in the hand there is nothing to lift first: the refusal says the goal already
    holds in the model (a retry would plan nothing again)."""
    scene = kitchen(akita_black_bowl_1=(0.063, -0.008, 0.925))
    obs = observe(scene)
    obs.robot_state[7:10] = scene["cream_cheese_1"].position + np.array([0.0, 0.0, 0.01])
    obs.robot_state[14:16] = [0.02, -0.02]  # closed on the cheese
    with pytest.raises(OutOfCompetence, match="already holds") as err:
        TampPolicy().check(Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), obs)
    assert err.value.details["reason"] == "goal_holds_in_model"
