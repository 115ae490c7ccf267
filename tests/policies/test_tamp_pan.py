"""Carrying the frying pan by its handle: picked up laden (what lies in it travels with it), turned
at the place so the hand stays within reach, and a real lh02 rollout with butter and pudding in it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from policies import primitives as P
from policies.runner import run_policy
from policies.tamp import TampPolicy
from policies.tamp.grasping import PlaceQuery, grasp_pose, place_hand_gap
from policies.tamp.knowledge import default_object_table
from sim.subtasks import Subtask
from tests.policies.test_tamp_planning import observe, pose

PAN_YAW = np.array([0.0, 0.0, 0.7071, 0.7071])  # lh02: the handle points along world +y
PAN_ON_STOVE = Subtask(
    "pick_place_on", "chefmate_8_frypan_1", "flat_stove_1_cook_region", "put the frying pan on the stove"
)


def lh02(**extra: tuple[float, float, float]) -> dict:
    """lh02's table as perception reports it (seed 0), with ``extra`` objects outside the set."""
    scene = {"chefmate_8_frypan_1": pose("chefmate_8_frypan_1", 0.036, -0.155, 0.899, PAN_YAW),
             "flat_stove_1": pose("flat_stove_1", -0.351, 0.198, 0.905)}
    return scene | {n: pose(n, *p) for n, p in extra.items()}


def test_a_laden_pan_is_picked_up_with_what_is_in_it_and_a_laden_bowl_is_not() -> None:
    full = lh02(butter_1=(0.058, -0.155, 0.92))  # in the pan: an object TAMP has no model of
    plan = [str(s) for s in TampPolicy().plan_for(PAN_ON_STOVE, observe(full)).plan]
    assert plan == ["(pick-laden chefmate_8_frypan_1 main_table_table)",
                    "(place-on chefmate_8_frypan_1 flat_stove_1_cook_region)"]
    bowls = {"akita_black_bowl_1": pose("akita_black_bowl_1", -0.1, 0.0, 0.898),
             "akita_black_bowl_2": pose("akita_black_bowl_2", -0.1, 0.0, 0.93),
             "plate_1": pose("plate_1", 0.06, 0.0, 0.902)}
    plan = [str(s) for s in TampPolicy().plan_for(Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"),
                                                   observe(bowls)).plan]
    assert plan[0] == "(pick akita_black_bowl_2 akita_black_bowl_1)"  # a bowl is unstacked first, not carried laden


def test_the_pan_is_turned_at_the_stove_so_its_handle_stays_in_reach() -> None:
    table = default_object_table()
    pan = table.objects["chefmate_8_frypan"]
    at = np.array([0.036, -0.155, 0.899])
    grasp = grasp_pose(pan, at, PAN_YAW)
    assert np.allclose(grasp.pos, [0.036, 0.045, 0.943], atol=1e-3)  # the handle's middle, 20 cm along +y
    stove = PlaceQuery((np.array([-0.201, 0.198]),), 0.938)
    kept = place_hand_gap(grasp, at, stove, table.hand)
    assert not kept.reachable  # the handle would put the hand at y = 0.40
    turned = place_hand_gap(grasp, at, stove, table.hand, spins=pan.place.spins)
    assert turned.reachable and turned.spin == pytest.approx(-np.pi / 2, abs=1e-3)
    assert np.allclose(turned.hand.pos[:2], [-0.001, 0.198], atol=2e-3)
    fingers = P.Pose(turned.hand.pos, turned.hand.quat).rotation.apply([1.0, 0.0, 0.0])
    assert abs(fingers[1]) == pytest.approx(1.0, abs=1e-3)  # still across the handle, which now points +x


# Where bc_articulated leaves the arm after turning lh02's stove knob (seeds 0 and 1, measured): hand at
# the knob, 4 cm above the table, elbow folded; from the second, lifting straight up ran joint 5 into
# its stop, and with the first, the pan's 90-degree turn at the stove ran joint 7 into its stop.
# And where its failed try at the pudding left it (lh02 seed 1, eval): joints 5 and 7 at their stops,
# the hand 128 deg from vertical; every policy after it had every action clipped to nothing.
AFTER_KNOB = {"knob_seed0": [0.38, 0.34, -0.03, -2.75, -1.01, 3.18, 1.61],
              "knob_seed1": [0.31, 0.37, 0.01, -2.69, -1.44, 3.2, 2.02],
              "wedged": [-0.47, 0.9, 0.35, -2.04, 2.87, 0.97, 2.85]}


@pytest.mark.sim
@pytest.mark.parametrize("arm", [None, *AFTER_KNOB])
def test_tamp_carries_the_filled_pan_onto_the_stove(arm: str | None) -> None:
    from sim.session import create_session
    from sim.suites import get_task

    session = create_session(get_task("roboharness_lh", "lh02_pan_stove"), seed=1)
    try:
        session.reset(seed=1)
        gt = session.ground_truth()  # scene set-up only: the pan filled as bc_pickplace leaves it, the arm placed
        m, d = gt["model"], gt["data"]
        pan = m.body("chefmate_8_frypan_1_main").id
        frame, origin = d.xmat[pan].reshape(3, 3), d.xpos[pan].copy()
        # the wedged hand hangs over the pan and would knock what is in it: that case carries it empty
        items = (
            () if arm == "wedged" else (("butter_1", (0.0, -0.022, 0.03)), ("chocolate_pudding_1", (0.0, 0.024, 0.035)))
        )
        for name, offset in items:
            body = m.body(f"{name}_main").id
            adr = m.jnt_qposadr[next(j for j in range(m.njnt) if m.jnt_bodyid[j] == body)]
            d.qpos[adr:adr + 3] = origin + frame @ np.asarray(offset)
        if arm is not None:
            for i, q in enumerate(AFTER_KNOB[arm]):
                d.qpos[m.joint(f"robot0_joint{i + 1}").qposadr[0]] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        for _ in range(300):
            mujoco.mj_step(m, d)
        for _ in range(5):  # let the controller take the arm's pose as its own
            session.step(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]))
        contents = [f"(On {name} chefmate_8_frypan_1)" for name, _ in items]
        assert all(p.satisfied for p in session.evaluate(contents))
        policy = TampPolicy()
        rollout = run_policy(session, policy, PAN_ON_STOVE, max_steps=400, record=False, finish_steps=200)
        assert rollout.success, (rollout.failure_reason, rollout.safety, policy.report()["events"])
        assert all(p.satisfied for p in session.evaluate(contents))  # nothing fell out on the way
        if arm == "wedged":
            assert "joints [5, 7] at their stops" in policy.report()["events"][0]
        else:
            assert rollout.safety["by_reason"].get("joint_limit", 0) == 0
    finally:
        session.close()


def test_what_lies_in_the_pan_is_no_obstacle_to_carrying_it() -> None:
    from policies.tamp.grounding import PlanGrounder
    from policies.tamp.planner import PlanStep

    scene = lh02(butter_1=(0.058, -0.155, 0.92), cream_cheese_1=(-0.2, -0.2, 0.909))
    g = PlanGrounder([PlanStep("pick-laden", ("chefmate_8_frypan_1", "main_table_table")),
                      PlanStep("place-on", ("chefmate_8_frypan_1", "flat_stove_1_cook_region"))],
                     default_object_table())
    ctx = P.MotionContext(observe(scene))
    assert g._riding(ctx, "chefmate_8_frypan_1") == ("butter_1",)  # in the basin; the cream cheese is not
    query = g._next_place(ctx, "chefmate_8_frypan_1")
    labels = {o.label for o in query.obstacles}
    assert "butter_1" not in labels and "cream_cheese_1" in labels
