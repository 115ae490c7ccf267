"""The TAMP grounding's collision geometry on crafted perceptions (no simulator): the arm parts
against a cabinet and an open drawer, the wrist turn joint 7 can make, the carry height, and
where in a drawer a bowl is set. Poses are as perceived in roboharness_lh scenes."""

from __future__ import annotations

import numpy as np
import pytest

from policies import primitives as P
from policies.tamp.geometry import drawer_walls, hand_clearance, wrist_turn
from policies.tamp.grasping import choose_grasp, grasp_pose, place_hand_gap
from policies.tamp.grounding import PlanGrounder
from policies.tamp.knowledge import default_object_table
from policies.tamp.planner import PlanStep
from sim.types import ROBOT_STATE_DIM, ObjectPose, Observation

YAW_PI = np.array([0.0, 0.0, 1.0, 0.0])
IDENT = np.array([0.0, 0.0, 0.0, 1.0])
TOP = "wooden_cabinet_1_top_region"
BOWL = "akita_black_bowl_1"
HOME_Q = np.array([0.0, 0.196, 0.0, -2.618, 0.0, 2.94, 0.785])  # robosuite's Panda start


def _obs(bowl: tuple[float, float, float], drawer: float, **others: tuple[float, float, float]) -> Observation:
    """An lh05/lh06-like scene: the cabinet at the robot's right facing +y, its top drawer at ``drawer``."""
    perception = {BOWL: ObjectPose(BOWL, np.array(bowl), IDENT),
                  "wooden_cabinet_1": ObjectPose("wooden_cabinet_1", np.array([-0.222, -0.244, 0.905]), YAW_PI)}
    for name, p in others.items():
        perception[name] = ObjectPose(name, np.array(p), IDENT)
    state = np.zeros(ROBOT_STATE_DIM)
    state[:7] = HOME_Q
    state[7:10] = [-0.208, 0.0, 1.173]
    state[10:14] = P.top_down_quat(0.0)
    state[14:16] = [0.039, -0.039]
    art = {"wooden_cabinet_1_top_level": drawer, "wooden_cabinet_1_middle_level": 0.0,
           "wooden_cabinet_1_bottom_level": 0.0}
    return Observation(step=0, robot_state=state, perception=perception, articulation=art)


def _grounder(*plan: PlanStep) -> PlanGrounder:
    return PlanGrounder(list(plan), default_object_table())


def test_a_bowl_in_an_open_drawer_is_grasped_where_the_fingers_fit_between_the_walls() -> None:
    table = default_object_table()
    obs = _obs((-0.225, -0.115, 1.063), -0.141)
    g = _grounder(PlanStep("pick-from", (BOWL, TOP)), PlanStep("stack", (BOWL, "plate_1")))
    ctx = P.MotionContext(obs)
    obstacles = g._obstacles(ctx, BOWL)
    spec = table.objects["akita_black_bowl"]
    robot_side = grasp_pose(spec, obs.perception[BOWL].position, IDENT, 0.0)
    assert hand_clearance(robot_side, obstacles, table.hand) < 0  # the outer finger lands on a side wall
    grasp, gap = choose_grasp(spec, obs.perception[BOWL].position, IDENT, obstacles, table.hand)
    assert gap > -0.002, gap
    # toward the drawer's front (world +y here: the cabinet is yawed by pi), never under the carcass
    assert grasp.pos[1] > obs.perception[BOWL].position[1]


def test_the_wrist_over_the_cabinet_rules_out_a_grasp_of_the_bowl_beside_it() -> None:
    """A bowl just in front of the closed cabinet's corner: the rim point toward the cabinet would
    bring the wrist links down onto its top (measured: the hand stalls 3 cm above the rim)."""
    table = default_object_table()
    obs = _obs((0.005, -0.144, 0.898), 0.0)
    ctx = P.MotionContext(obs)
    obstacles = _grounder()._obstacles(ctx, BOWL)
    spec = table.objects["akita_black_bowl"]
    toward_cabinet = grasp_pose(spec, obs.perception[BOWL].position, IDENT, np.pi / 2)  # rim on the -y side
    away = grasp_pose(spec, obs.perception[BOWL].position, IDENT, -np.pi / 2)
    assert hand_clearance(toward_cabinet, obstacles, table.hand) < 0
    assert hand_clearance(away, obstacles, table.hand) > table.hand.min_gap


def test_an_open_drawer_has_four_walls_around_its_interior() -> None:
    walls = drawer_walls(np.array([0.0, 0.0, 1.07]), 0.0, (0.10, 0.075), 1.125, 0.008, 0.045, TOP)
    assert len(walls) == 4
    assert all(w.distance(np.zeros(2)) > 0.07 for w in walls)  # the interior is free
    assert min(w.distance(np.array([0.0, -0.1])) for w in walls) < 0  # the front (handle side) is not


def test_the_wrist_turns_the_way_joint_7_has_room_for() -> None:
    start = P.Pose(np.array([-0.2, 0.0, 1.15]), P.top_down_quat(0.0))
    near_hi, near_lo = HOME_Q.copy(), HOME_Q.copy()
    near_hi[6], near_lo[6] = 2.6, -2.6
    a = wrist_turn(near_hi, start, np.pi / 2)
    b = wrist_turn(near_lo, start, np.pi / 2)
    assert np.isclose(abs(a), np.pi / 2) and np.isclose(abs(b), np.pi / 2)
    assert np.sign(a) != np.sign(b)  # the same grasp, reached by opposite turns
    assert np.isclose(wrist_turn(HOME_Q, start, 0.3), 0.3)  # with room either way: the short turn


def test_the_wrist_turn_counts_the_roll_that_follows_it() -> None:
    # Before laying a bottle the wrist turns, then the hand rolls 51 deg about world x, which runs
    # joint 7 about -0.46 rad further here: the short turn would end at its stop (lh07 seeds 5 and 8).
    q = np.array([-0.04, -0.02, -0.16, -2.14, 0.89, 1.77, -1.9])
    start = P.Pose(np.array([-0.18, -0.02, 1.2]), P.top_down_quat(0.0))
    roll = np.array([np.radians(51.0), 0.0, 0.0])
    assert np.isclose(wrist_turn(q, start, 1.0), 1.0)
    assert np.isclose(wrist_turn(q, start, 1.0, then=roll), 1.0 - np.pi)  # the same fingers, the other way round


def test_a_bowl_carried_out_of_the_drawer_is_lifted_over_its_front_wall() -> None:
    obs = _obs((-0.225, -0.115, 1.063), -0.141, plate_1=(0.036, 0.197, 0.902))
    g = _grounder(PlanStep("pick-from", (BOWL, TOP)), PlanStep("stack", (BOWL, "plate_1")))
    ctx = P.MotionContext(obs)
    g._held, g._in_hand = BOWL, np.array([0.0, 0.03, -0.045])
    over = g._carry_clearance(BOWL, np.array([-0.225, -0.115, 1.1]), np.array([0.036, 0.197, 0.93]),
                              g._obstacles(ctx, BOWL, ("plate_1",)))
    clear = g._carry_clearance(BOWL, np.array([0.0, 0.1, 0.95]), np.array([0.036, 0.197, 0.93]), [])
    assert over.safe_z > g.clearance.safe_z + 0.03
    assert clear.safe_z == g.clearance.safe_z


def test_a_bowl_goes_into_the_drawer_off_centre_where_the_hand_fits() -> None:
    table = default_object_table()
    obs = _obs((0.014, -0.06, 0.898), -0.141)
    g = _grounder(PlanStep("pick", (BOWL, "main_table_table")), PlanStep("place-in", (BOWL, TOP)))
    ctx = P.MotionContext(obs)
    query = g._place_query(g._scene(ctx), ctx, BOWL, TOP, "place-in")
    assert query is not None and len(query.candidates) > 1
    centre = g._scene(ctx).regions[TOP].centre
    spec = table.objects["akita_black_bowl"]
    grasp = grasp_pose(spec, obs.perception[BOWL].position, IDENT, 0.0)  # rim on the robot side
    choice = place_hand_gap(grasp, obs.perception[BOWL].position, query, table.hand)
    gap, xy = choice.clearance, choice.xy
    hx, hy = table.fixtures["wooden_cabinet"].regions["top_region"].place_half_size
    assert abs(xy[0] - centre[0]) <= hx + 1e-9 and abs(xy[1] - centre[1]) <= hy + 1e-9
    # set toward the far side (+x: the hand holds the rim on the robot side), so the outer finger
    # keeps off the near wall: more room than at the centre
    centred = type(query)(query.candidates[:1], query.z, query.obstacles)
    assert (
        xy[0] > centre[0]
        and gap > place_hand_gap(grasp, obs.perception[BOWL].position, centred, table.hand).clearance + 0.005
    )


def test_a_place_in_comes_down_beside_what_is_already_inside_not_onto_it() -> None:
    """lh08's tray took four things, each released at its centre onto the one before: a place-in
    candidate where the held object would come down on a content ranks after the free ones."""
    from policies.tamp.geometry import Obstacle
    from policies.tamp.grasping import PlaceQuery

    table = default_object_table()
    obs = _obs((0.014, -0.06, 0.898), -0.141)
    g = _grounder(PlanStep("pick", (BOWL, "main_table_table")), PlanStep("place-in", (BOWL, TOP)))
    centre = g._scene(P.MotionContext(obs)).regions[TOP].centre
    inside = "akita_black_bowl_2"  # the grounder sees what stands in the drawer as its contents
    obs = _obs((0.014, -0.06, 0.898), -0.141, **{inside: (float(centre[0]), float(centre[1]), float(centre[2]) - 0.01)})
    ctx = P.MotionContext(obs)
    query = g._place_query(g._scene(ctx), ctx, BOWL, TOP, "place-in")
    assert query is not None and [ob.label for ob in query.contents] == [inside]
    assert (
        query.room(query.candidates[0]) < 0 and query.held_radius == table.objects["akita_black_bowl"].footprint_radius
    )
    # a tray-sized box (0.19 m x 0.06 m of origins) with a box of cookies at its centre
    tray = np.array([-0.07, 0.18])
    grid = [tray] + [tray + np.array([u, v]) for u in np.linspace(-0.094, 0.094, 5)
                     for v in np.linspace(-0.028, 0.028, 5) if u or v]
    cookies = Obstacle(np.array([-0.065, 0.18, 0.917]), 0.04, 0.96, label="cookies_1")
    held = np.array([-0.2, -0.04, 0.94])
    grasp = P.top_down_pose(held + np.array([0.0, 0.0, 0.01]), 0.0)
    seen = PlaceQuery(tuple(grid), 1.03, (cookies,), contents=(cookies,), held_radius=0.04)
    unseen = PlaceQuery(tuple(grid), 1.03, (cookies,))
    assert np.allclose(place_hand_gap(grasp, held, unseen, table.hand).xy, tray)  # before: onto the cookies
    chosen = place_hand_gap(grasp, held, seen, table.hand).xy
    assert seen.room(chosen) == 0.0 and np.linalg.norm(chosen - cookies.centre[:2]) >= 0.08


def test_an_object_outside_the_set_is_the_obstacle_its_perceived_box_is():
    """The box (measured as the object lies, turned by its heading) says how tall and long it is; with no
    box, the hand model's conservative column stands for it."""
    from scipy.spatial.transform import Rotation

    from policies.tamp.grounding import unknown_obstacle
    from policies.tamp.knowledge import HandModel
    from sim.types import ObjectPose

    hand = HandModel.model_validate({})
    box = np.array([[-0.07, -0.02, 0.0], [0.07, 0.02, 0.06]])
    turned = Rotation.from_euler("z", np.pi / 2).as_quat()
    ob = unknown_obstacle("ketchup_1", ObjectPose("ketchup_1", np.array([0.1, 0.2, 0.9]), turned, box=box), hand)
    assert ob.top == pytest.approx(0.96) and ob.half_size == pytest.approx((0.07, 0.02))
    assert ob.distance(np.array([0.1, 0.2 + 0.06])) < 0 < ob.distance(np.array([0.1 + 0.06, 0.2]))  # long along y
    ob = unknown_obstacle("k_1", ObjectPose("k_1", np.array([0.1, 0.2, 0.9]), turned), hand)
    assert ob.top == pytest.approx(0.9 + hand.unknown_height) and ob.radius == hand.unknown_radius
