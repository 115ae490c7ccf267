"""TAMP in a real LIBERO session (libero_goal scene): it plans from perception only, succeeds on a
known-object pick-and-place (goal predicate from the simulator), and refuses what it cannot do."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from lab.bench.tamp import TAMP_CASES, tamp_rows
from policies.runner import run_policy
from policies.tamp import TampPolicy
from sim.port import SimSession
from sim.subtasks import Subtask

pytestmark = pytest.mark.sim


class NoGroundTruth:
    """The session as an agent-facing policy may see it: ground truth is off limits."""

    def __init__(self, session: SimSession):
        self._s = session

    def ground_truth(self) -> dict[str, Any]:
        raise AssertionError("TAMP must plan from perception, not from the simulator's ground truth")

    def __getattr__(self, name: str) -> Any:
        return getattr(self._s, name)


def test_tamp_puts_the_bowl_on_the_plate(fresh: SimSession) -> None:
    policy = TampPolicy()
    subtask = Subtask("pick_place_on", "akita_black_bowl_1", "plate_1", "put the bowl on the plate")
    rollout = run_policy(NoGroundTruth(fresh), policy, subtask, max_steps=400, record=False)  # type: ignore[arg-type]
    assert rollout.success, (rollout.failure_reason, rollout.message, policy.report())
    assert fresh.evaluate(["(On akita_black_bowl_1 plate_1)"])[0].satisfied
    # the task's whole goal (this one predicate) held from some step of the rollout on: LIBERO's done
    held = fresh.goal_first_held_at
    assert held is not None and 0 < held <= rollout.steps
    fresh.reset(seed=0, init_state=0)
    assert fresh.goal_first_held_at is None
    # picked from the table zone the scene's map puts it in (a neutral name), then stacked on the plate
    assert [str(s) for s in policy.planned.plan] == ["(pick akita_black_bowl_1 main_table_zone_5)",
                                                     "(stack akita_black_bowl_1 plate_1)"]


def test_a_bowl_left_off_the_plates_centre_is_set_down_again_onto_it(fresh: SimSession) -> None:
    """A bowl dropped on the plate 4.5 cm from its centre: TAMP's model has it on the plate, LIBERO's On (3 cm)
    does not. Asked for the goal, TAMP picks it from there and sets it down centred."""
    sim = fresh.ground_truth()["sim"]
    plate = fresh.ground_truth()["object_poses"]["plate_1"].position
    qpos = sim.data.get_joint_qpos("akita_black_bowl_1_joint0").copy()
    qpos[:3] = [plate[0] + 0.045, plate[1], plate[2] + 0.05]
    sim.data.set_joint_qpos("akita_black_bowl_1_joint0", qpos)
    for _ in range(20):  # let it drop onto the plate
        fresh.step(np.array([0, 0, 0, 0, 0, 0, -1.0]))
    on = "(On akita_black_bowl_1 plate_1)"
    assert not fresh.evaluate([on])[0].satisfied
    policy = TampPolicy()
    rollout = run_policy(NoGroundTruth(fresh), policy, Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"),  # type: ignore[arg-type]
                         max_steps=400, record=False)
    assert policy.report()["sets_down_again"]
    assert rollout.success and fresh.evaluate([on])[0].satisfied, (rollout.message, policy.report())


@pytest.mark.parametrize("subtask,reason", [
    (Subtask("open", "wooden_cabinet_1_middle_region"), "no action of the domain achieves"),
    (Subtask("turn_on", "flat_stove_1"), "no action that opens anything, turns a knob"),
    (Subtask("pick_place_on", "wine_bottle_1", "wooden_cabinet_1_top_side"), "no grasp model"),
    (Subtask("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region"), "is-open"),
])
def test_tamp_refuses_outside_its_competence_before_acting(fresh: SimSession, subtask: Subtask, reason: str) -> None:
    start, step = fresh.observe().robot_state.copy(), fresh.observe().step
    rollout = run_policy(fresh, TampPolicy(), subtask, max_steps=50, record=False)
    assert rollout.failure_reason == "out_of_competence" and rollout.steps == 0
    assert reason in rollout.message
    # not a step taken; the goal check's forward pass refreshes derived quantities (~5e-6)
    assert fresh.observe().step == step and np.allclose(fresh.observe().robot_state, start, atol=1e-5)


@pytest.mark.parametrize("level", ["top", "middle"])
def test_tamp_pushes_a_drawer_pulled_all_the_way_out_shut(fresh: SimSession, level: str) -> None:
    """From LIBERO's start, with a drawer of the cabinet out 16 cm: the handle's place from the fixture's
    perceived pose and its model, the push from perception alone, and LIBERO's Close holds."""
    truth = fresh.ground_truth()
    model, data = truth["model"], truth["data"]
    data.qpos[model.jnt_qposadr[model.joint(f"wooden_cabinet_1_{level}_level").id]] = -0.16
    truth["sim"].forward()
    region = f"wooden_cabinet_1_{level}_region"
    assert not fresh.evaluate([f"(Close {region})"])[0].satisfied
    policy = TampPolicy()
    rollout = run_policy(NoGroundTruth(fresh), policy, Subtask("close", region), 300, record=False)  # type: ignore[arg-type]
    assert [str(s) for s in policy.planned.plan] == [f"(push-shut {region})"]
    assert rollout.success and fresh.evaluate([f"(Close {region})"])[0].satisfied, (rollout.message, policy.log)


def test_a_grasp_blocked_by_an_open_drawer_is_a_failure_with_its_reason(fresh: SimSession) -> None:
    """libero_goal with the middle drawer open: the fingers come down on the drawer beside the bowl
    and close there, 7 cm above the rim. TAMP must not go on to 'place' an empty hand: it stops and says
    why (the capability matrix's TAMP-after-bc_articulated cell)."""
    from lab.expert.expert import PrivilegedExpert

    opened = run_policy(fresh, PrivilegedExpert(fresh), Subtask("open", "wooden_cabinet_1_middle_region"), 300,
                        record=False, finish_steps=60)
    assert opened.success
    policy = TampPolicy()
    rollout = run_policy(fresh, policy, Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), 400, record=False)
    assert not rollout.success and rollout.steps > 0
    # the hand stops on the drawer, well above the rim: the reason says so, and what it came down on
    assert "above the grasp of akita_black_bowl_1" in rollout.message and "wooden_cabinet_1" in rollout.message, (
        rollout.message, policy.report())
    assert not any(e.startswith("place ") for e in policy.report()["events"])  # no place of an empty hand


def test_a_second_thing_for_the_stove_goes_beside_the_first_which_is_moved_to_one_end(fresh: SimSession) -> None:
    """The stove's burner area counts an origin within 5 cm of its centre: the cream cheese set at the centre
    leaves the bowl no room. TAMP moves the cheese to one end of that box, sets the bowl at the other, and
    both are on the stove (without this it moved the cheese off the stove to make room)."""
    on = ["(On cream_cheese_1 flat_stove_1_cook_region)", "(On akita_black_bowl_1 flat_stove_1_cook_region)"]
    first = run_policy(NoGroundTruth(fresh), TampPolicy(), Subtask("pick_place_on", "cream_cheese_1",  # type: ignore[arg-type]
                       "flat_stove_1_cook_region"), 400, record=False, finish_steps=150)
    assert first.success, first.message
    policy = TampPolicy()
    second = run_policy(NoGroundTruth(fresh), policy, Subtask("pick_place_on", "akita_black_bowl_1",  # type: ignore[arg-type]
                        "flat_stove_1_cook_region"), 400, record=False, finish_steps=150)
    events = policy.report()["events"]
    assert second.success and any(e.startswith("making room on flat_stove_1_cook_region") for e in events), events
    assert all(p.satisfied for p in fresh.evaluate(on)), (fresh.evaluate(on), events)


def test_no_room_beside_the_first_is_a_failure_that_leaves_the_first_there(fresh: SimSession) -> None:
    """The plate (13.7 cm across) fits beside the cream cheese along neither axis of the stove's goal box:
    TAMP says so before picking it up, and the cheese stays on the stove (it is neither stacked on nor
    taken off)."""
    cheese = "(On cream_cheese_1 flat_stove_1_cook_region)"
    first = run_policy(fresh, TampPolicy(), Subtask("pick_place_on", "cream_cheese_1", "flat_stove_1_cook_region"),
                       400, record=False, finish_steps=150)
    assert first.success, first.message
    policy = TampPolicy()
    second = run_policy(fresh, policy, Subtask("pick_place_on", "plate_1", "flat_stove_1_cook_region"), 400,
                        record=False)
    assert not second.success and "no room for plate_1 beside cream_cheese_1" in second.message, second.message
    assert not any(e.startswith("grasp plate_1") for e in policy.report()["events"])
    assert fresh.evaluate([cheese])[0].satisfied


def test_a_plate_held_by_its_rim_swings_to_hang_and_is_set_down_edge_first_to_lie_flat() -> None:
    """libero_goal's plate to the front of the stove: lifted by its rim, the plate swings to hang from the
    fingers. Set down hanging, it lands on edge and falls out of the zone; set down edge first and swung
    over that edge, it lies flat in the zone, and the goal still holds once the hand has let go."""
    from scipy.spatial.transform import Rotation

    from sim.session import create_session
    from sim.suites import get_task

    session = create_session(get_task("libero_goal", "push_the_plate_to_the_front_of_the_stove"), seed=0,
                             init_state=0)
    try:
        session.reset(seed=0, init_state=0)
        policy = TampPolicy()
        rollout = run_policy(NoGroundTruth(session), policy, Subtask("pick_place_on", "plate_1", "main_table_zone_7"),
                             400, record=False, finish_steps=200)  # type: ignore[arg-type]
        events = policy.report()["events"]
        assert any("swung to hang" in e for e in events) and any(e.startswith("set down plate_1 edge first")
                                                                  for e in events), events
        assert rollout.success, (rollout.message, events)
        plate = session.observe().perception["plate_1"]
        up = Rotation.from_quat(plate.quaternion).apply([0.0, 0.0, 1.0])
        assert up[2] > np.cos(np.radians(15.0)), up  # lying flat, not on edge
        assert session.evaluate(["(On plate_1 main_table_zone_7)"])[0].satisfied
    finally:
        session.close()


@pytest.mark.slow
def test_tamp_known_object_pick_place_rate_over_ten_initial_states(goal_session: SimSession) -> None:
    cases = tuple(c for c in TAMP_CASES if c.name == "bowl_on_plate" and c.perturbation is None)
    (row,) = tamp_rows(goal_session, range(10), cases)
    assert row["success_rate"] >= 0.8, row
