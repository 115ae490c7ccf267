"""LiberoSession on a real LIBERO env (libero_goal, "open the middle drawer of the cabinet").

One env is shared by the whole module: each costs seconds and ~2 GB.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput, InvalidState, NotFound
from sim import goals
from sim.port import SimSession
from sim.session import LiberoSession, create_session
from sim.suites import get_task
from sim.types import ROBOT_STATE_DIM, ROBOT_STATE_LAYOUT

pytestmark = pytest.mark.sim

TASK = ("libero_goal", "open_the_middle_drawer_of_the_cabinet")
DRAWER_JOINT = "wooden_cabinet_1_middle_level"


@pytest.fixture(scope="module")
def session():
    s = create_session(get_task(*TASK), seed=0)
    yield s
    s.close()
    s.close()  # idempotent
    with pytest.raises(InvalidState):  # a closed session refuses calls instead of crashing in MuJoCo
        s.observe()


@pytest.fixture
def fresh(session: LiberoSession) -> LiberoSession:
    session.set_perturbation(None)
    session.reset(seed=0)
    return session


def _poses(obs):
    return {k: (v.position.copy(), v.quaternion.copy()) for k, v in obs.perception.items()}


def test_session_implements_the_port_and_reports_the_task(fresh: LiberoSession):
    assert isinstance(fresh, SimSession)
    assert fresh.instruction == "open the middle drawer of the cabinet"
    names = fresh.object_names()
    assert {"akita_black_bowl_1", "plate_1", "wooden_cabinet_1", "flat_stove_1"} <= set(names)
    assert fresh.n_init_states == 50


def test_observation_has_robot_state_perception_and_articulation(fresh: LiberoSession):
    obs = fresh.observe()
    assert obs.step == 0 and obs.images == {}
    assert obs.robot_state.shape == (ROBOT_STATE_DIM,)
    a, b = ROBOT_STATE_LAYOUT["eef_quat"]
    assert np.linalg.norm(obs.robot_state[a:b]) == pytest.approx(1.0)
    assert set(obs.perception) == set(fresh.object_names())
    assert DRAWER_JOINT in obs.articulation and "flat_stove_1_button" in obs.articulation
    # zero pose noise by default: perception equals ground truth
    gt = fresh.ground_truth()["object_poses"]
    for name, pose in obs.perception.items():
        np.testing.assert_array_equal(pose.position, gt[name].position)


def test_each_part_has_its_fixtures_own_state_ranges(fresh: LiberoSession):
    model = fresh.articulation_model()
    assert model[DRAWER_JOINT] == {"open": [-0.16, -0.14], "close": [0.0, 0.005]}  # LIBERO's WoodenCabinet
    assert model["flat_stove_1_button"] == {"turnon": [0.5, 2.1], "turnoff": [-0.005, 0.0]}
    assert set(model) <= set(fresh.observe().articulation)


def test_a_drawers_sweep_from_its_fixtures_model_covers_where_the_drawer_is_when_pulled_out(fresh: LiberoSession):
    """The slide's world axis and range (articulation_geometry) with the cabinet's perceived box give the
    rectangle describe_scene calls the drawer's sweep; pulled all the way out, the drawer's own geoms lie
    in it (within 1 cm), and the bowl LIBERO sets in front of this cabinet stands in it."""
    from tools.understanding.scene import describe_scene

    geometry = fresh.articulation_geometry()
    assert geometry[DRAWER_JOINT]["kind"] == "slide" and geometry["flat_stove_1_button"]["kind"] == "hinge"
    assert np.linalg.norm(geometry[DRAWER_JOINT]["axis"]) == pytest.approx(1.0)
    assert geometry[DRAWER_JOINT]["limits"] == pytest.approx([-0.16, 0.01])
    obs = fresh.observe()
    desc = describe_scene(obs.perception, obs.articulation, articulation_model=fresh.articulation_model(),
                          articulation_geometry=geometry)
    part = next(a for a in desc.articulated if a.joint == DRAWER_JOINT)
    sweep = np.asarray(part.sweep)
    lo, hi = sweep.min(axis=0), sweep.max(axis=0)
    bowl = obs.perception["akita_black_bowl_1"].position
    assert np.all(lo <= bowl[:2]) and np.all(bowl[:2] <= hi)

    gt = fresh.ground_truth()
    model, data = gt["model"], gt["data"]
    jid = model.joint(DRAWER_JOINT).id
    drawer, offset = model.jnt_bodyid[jid], gt["frame_offset"][:2]

    def geoms() -> np.ndarray:
        return np.array([data.geom_xpos[g][:2] + offset for g in range(model.ngeom) if model.geom_bodyid[g] == drawer])

    shut = geoms()
    data.qpos[model.jnt_qposadr[jid]] = -0.16
    gt["sim"].forward()
    out = geoms()
    assert np.linalg.norm(out.mean(axis=0) - shut.mean(axis=0)) == pytest.approx(0.16, abs=0.005)  # it came out
    # what comes out past the closed front (sweep corner 0 -> 1 runs along the opening) lies in the sweep,
    # and its front panel reaches the sweep's far edge
    along = (sweep[1] - sweep[0]) / np.linalg.norm(sweep[1] - sweep[0])
    past = out[(out - sweep[0]) @ along > 0]
    assert len(past) and np.all(past.min(axis=0) >= lo - 0.01) and np.all(past.max(axis=0) <= hi + 0.01)
    assert float(((out - sweep[0]) @ along).max()) == pytest.approx(np.linalg.norm(sweep[1] - sweep[0]), abs=0.015)


def test_the_table_is_perceived_with_its_box_and_the_objects_stand_on_it(fresh: LiberoSession):
    table = fresh.table()
    assert table is not None and table.box is not None
    top = table.position[2] + table.box[1][2]
    plate = fresh.observe().perception["plate_1"]
    assert abs(plate.position[2] - top) < 0.05  # the plate rests on its top
    lo, hi = table.position[:2] + table.box[0][:2], table.position[:2] + table.box[1][:2]
    assert (lo < plate.position[:2]).all() and (plate.position[:2] < hi).all()


def test_eef_quaternion_is_the_grip_site_frame_not_the_hand_body(fresh: LiberoSession):
    import mujoco

    gt = fresh.ground_truth()
    m, d = gt["model"], gt["data"]
    site_z = d.site_xmat[m.site("gripper0_grip_site").id].reshape(3, 3)[:, 2]
    q = fresh.observe().robot_state[10:14]  # x y z w
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.array([q[3], q[0], q[1], q[2]]))
    np.testing.assert_allclose(r.reshape(3, 3)[:, 2], site_z, atol=1e-9)
    assert site_z[2] < -0.9  # the site's z points down at the start pose
    hand = gt["env"]._get_observations(force_update=True)["robot0_eef_quat"]
    assert not np.allclose(np.abs(hand), np.abs(q), atol=1e-3)  # the hand body is 90 degrees off


def test_same_seed_gives_identical_poses_bit_for_bit(session: LiberoSession):
    a = session.reset(seed=7)
    b = session.reset(seed=7)
    c = session.reset(seed=8)
    pa, pb, pc = _poses(a), _poses(b), _poses(c)
    for name in pa:
        np.testing.assert_array_equal(pa[name][0], pb[name][0])
        np.testing.assert_array_equal(pa[name][1], pb[name][1])
    np.testing.assert_array_equal(a.robot_state, b.robot_state)
    assert any(not np.array_equal(pa[n][0], pc[n][0]) for n in pa)


def test_same_seed_and_actions_give_the_same_trajectory(session: LiberoSession):
    actions = np.random.default_rng(3).uniform(-1, 1, size=(15, 7))
    runs = []
    for _ in range(2):
        session.reset(seed=11)
        for a in actions:
            obs = session.step(a)
        runs.append(obs)
    np.testing.assert_array_equal(runs[0].robot_state, runs[1].robot_state)
    for name in runs[0].perception:
        np.testing.assert_array_equal(runs[0].perception[name].position, runs[1].perception[name].position)


def test_reset_leaves_the_global_numpy_generator_alone(session: LiberoSession):
    np.random.seed(123)
    expected = np.random.random()
    np.random.seed(123)
    session.reset(seed=4)
    assert np.random.random() == expected


def test_reset_from_libero_init_states(session: LiberoSession):
    a = _poses(session.reset(init_state=0))
    b = _poses(session.reset(init_state=0))
    c = _poses(session.reset(init_state=1))
    assert all(np.array_equal(a[n][0], b[n][0]) for n in a)
    assert any(not np.allclose(a[n][0], c[n][0]) for n in a)


def test_step_moves_the_end_effector_and_clips_actions(fresh: LiberoSession):
    start = fresh.observe().robot_state[7:10].copy()
    for _ in range(10):
        obs = fresh.step(np.array([1.0, 0, 0, 0, 0, 0, -1]))
    assert obs.step == 10
    moved = obs.robot_state[7] - start[0]
    assert 0.05 < moved < 0.2  # about 1.3 cm/step at a = 1 after a short lag
    fresh.reset(seed=0)
    for _ in range(10):
        clipped = fresh.step(np.array([5.0, 0, 0, 0, 0, 0, -3]))
    np.testing.assert_allclose(clipped.robot_state, obs.robot_state, atol=1e-9)


def test_render_on_demand_at_the_requested_size(fresh: LiberoSession):
    obs = fresh.observe(cameras=("agentview", "wrist"), size=96)
    assert set(obs.images) == {"agentview", "wrist"}
    for img in obs.images.values():
        assert img.shape == (96, 96, 3) and img.dtype == np.uint8
        assert img.std() > 5  # a real scene, not a blank frame
    assert fresh.observe(cameras=("agentview",), size=64).images["agentview"].shape == (64, 64, 3)
    assert not np.array_equal(obs.images["agentview"], obs.images["wrist"])


def test_frustum_culling_does_not_change_a_pixel(fresh: LiberoSession):
    renderer = fresh._renderer
    data = fresh.ground_truth()["data"]
    for cam in ("agentview", "wrist"):
        renderer.cull = False
        full = renderer.render(data, cam, 64)
        renderer.cull = True
        culled = renderer.render(data, cam, 64)
        np.testing.assert_array_equal(full, culled)
    assert renderer.outside_frustum(data, renderer.camera_id("wrist")).sum() > 0


def test_every_size_from_one_context_equals_a_context_of_that_size(fresh: LiberoSession):
    """Frames of several sizes come from one uploaded context (a viewport of its buffer); each must be
    the frame MuJoCo's own renderer draws with a buffer of exactly that size, in any order of sizes."""
    import mujoco

    renderer = fresh._renderer
    data = fresh.ground_truth()["data"]
    renderer.cull = False  # the reference renderer does not cull; culling is tested on its own above
    try:
        ours = {size: renderer.render(data, "agentview", size) for size in (256, 64, 200, 64)}
        model = renderer.render_model
        for size, image in ours.items():
            with mujoco.Renderer(model, height=size, width=size) as ref:
                ref.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
                ref.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
                ref.update_scene(data, camera=renderer.camera_id("agentview"), scene_option=renderer._option)
                expected = ref.render()
            np.testing.assert_array_equal(image, expected, err_msg=f"size {size}")
    finally:
        renderer.cull = True


def test_simplified_meshes_render_close_to_full_detail(fresh: LiberoSession):
    from sim.rendering import FastRenderer

    data = fresh.ground_truth()["data"]
    lod = fresh._renderer
    full = FastRenderer(fresh.ground_truth()["model"], mesh_cell=0)
    try:
        for cam in ("agentview", "wrist"):
            a = full.render(data, cam, 128).astype(int)
            b = lod.render(data, cam, 128).astype(int)
            assert np.abs(a - b).mean() < 2.0, cam  # of 255 levels
    finally:
        full.close()
    assert lod.render_model.mesh_facenum.sum() < 0.75 * full.render_model.mesh_facenum.sum()


def test_opening_the_drawer_turns_open_true_and_completes_the_goal(fresh: LiberoSession):
    before = fresh.goal_status()
    assert before.success is False and before.progress == 0.0
    assert [p.predicate for p in before.predicates] == ["(Open wooden_cabinet_1_middle_region)"]
    gt = fresh.ground_truth()
    gt["sim"].data.set_joint_qpos(DRAWER_JOINT, -0.155)  # LIBERO: open when joint < -0.14
    after = fresh.goal_status()
    assert after.success is True and after.progress == 1.0
    assert fresh.evaluate(["(Open wooden_cabinet_1_middle_region)", "(Open wooden_cabinet_1_top_region)",
                           "(Close wooden_cabinet_1_top_region)"]) == [
        goals.PredicateStatus("(Open wooden_cabinet_1_middle_region)", True),
        goals.PredicateStatus("(Open wooden_cabinet_1_top_region)", False),
        goals.PredicateStatus("(Close wooden_cabinet_1_top_region)", False),  # LIBERO: closed only if > 0
    ]
    assert fresh.observe().articulation[DRAWER_JOINT] == pytest.approx(-0.155)


def test_on_predicate_follows_the_bowl(fresh: LiberoSession):
    gt = fresh.ground_truth()
    assert fresh.evaluate(["(On akita_black_bowl_1 plate_1)"])[0].satisfied is False
    plate = gt["object_poses"]["plate_1"].position
    sim = gt["sim"]
    qpos = sim.data.get_joint_qpos("akita_black_bowl_1_joint0").copy()
    qpos[:3] = [plate[0], plate[1], plate[2] + 0.05]
    sim.data.set_joint_qpos("akita_black_bowl_1_joint0", qpos)
    for _ in range(15):  # let it drop onto the plate (On needs contact)
        fresh.step(np.array([0, 0, 0, 0, 0, 0, -1.0]))
    assert fresh.evaluate(["(On akita_black_bowl_1 plate_1)"])[0].satisfied is True


def test_staged_progress_counts_stages_reached_in_order(fresh: LiberoSession):
    env = fresh.ground_truth()["env"]
    sim = fresh.ground_truth()["sim"]
    stages = [["(Open wooden_cabinet_1_top_region)"], ["(Close wooden_cabinet_1_top_region)"]]
    status = goals.goal_status(env, stages)
    assert (status.n_stages, status.stages_completed, status.progress) == (2, 0, 0.0)
    assert len(status.predicates) == 3  # the BDDL goal plus the two stage predicates
    sim.data.set_joint_qpos("wooden_cabinet_1_top_level", -0.155)
    sim.forward()
    latched = goals.advance_latch(env, stages, 0)
    assert latched == 1
    assert goals.goal_status(env, stages, latched).progress == 0.5
    sim.data.set_joint_qpos("wooden_cabinet_1_top_level", 0.005)  # pushed shut again
    sim.forward()
    assert goals.goal_status(env, stages, 0).stages_completed == 1  # only stage 2 holds now
    assert goals.advance_latch(env, stages, latched) == 2
    assert goals.goal_status(env, stages, 2).progress == 1.0


@pytest.mark.parametrize("bad", ["Open wooden_cabinet_1_top_region", "(Fly plate_1)", "(On plate_1)", "()", 3])
def test_malformed_predicates_are_invalid_input(session: LiberoSession, bad):
    with pytest.raises(InvalidInput) as exc:
        session.evaluate([bad])
    assert exc.value.field == "predicates"


def test_unknown_object_in_a_predicate_suggests_names(session: LiberoSession):
    with pytest.raises(NotFound) as exc:
        session.evaluate(["(On akita_black_bowl plate_1)"])
    assert "akita_black_bowl_1" in exc.value.suggestions


@pytest.mark.parametrize("kwargs,field", [
    ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"), ({"init_state": 50}, "init_state"),
    ({"init_state": -1}, "init_state"),
])
def test_bad_reset_input_names_the_field(session: LiberoSession, kwargs, field):
    with pytest.raises(InvalidInput) as exc:
        session.reset(**kwargs)
    assert exc.value.field == field


def test_bad_observe_and_step_input(session: LiberoSession):
    with pytest.raises(InvalidInput) as exc:
        session.observe(cameras=("agentview",), size=4)
    assert exc.value.field == "size"
    with pytest.raises(InvalidInput) as exc:
        session.observe(cameras=("ceiling",))
    assert exc.value.field == "cameras"
    with pytest.raises(InvalidInput) as exc:
        session.step(np.zeros(6))
    assert exc.value.field == "action"
    with pytest.raises(InvalidInput):
        session.step(np.array([np.nan] * 7))


def test_recording_an_episode_to_mp4_and_states(fresh: LiberoSession, tmp_path):
    from sim.recording import EpisodeRecorder, load_states, read_video

    rec = EpisodeRecorder(camera="agentview", fps=10)
    rec.record(fresh.observe(cameras=("agentview",), size=64))
    for _ in range(4):
        a = np.array([0.5, 0, 0, 0, 0, 0, -1])
        rec.record(fresh.step(a), a)
        rec.capture(fresh, size=64)
    paths = rec.save(tmp_path / "ep", video="mp4")
    states = load_states(paths["states"])
    assert states["states"].shape == (5, ROBOT_STATE_DIM)
    assert list(states["steps"]) == [0, 1, 2, 3, 4]
    frames = read_video(paths["video"])
    assert len(frames) == 5 and frames[0].shape == (64, 64, 3)


def test_perception_reports_each_objects_box_in_its_upright_frame(fresh: LiberoSession):
    """The box is the object's collision geometry relative to its origin, turned into its upright frame:
    the bowl (10.7 cm wide, 5 cm tall, origin at its base) reads the same whatever its yaw; fixtures carry
    theirs too (the cabinet, drawers shut: 25.5 x 22 x 22 cm), so a planner can describe a support it
    never modelled."""
    p = fresh.observe().perception
    lo, hi = p["akita_black_bowl_1"].box
    assert hi[0] - lo[0] == pytest.approx(0.107, abs=0.004) and hi[1] - lo[1] == pytest.approx(0.107, abs=0.004)
    assert lo[2] == pytest.approx(0.0, abs=0.005) and hi[2] == pytest.approx(0.05, abs=0.005)
    assert sorted((p["cream_cheese_1"].box[1] - p["cream_cheese_1"].box[0])[:2]) == pytest.approx([0.042, 0.082],
                                                                                                  abs=0.004)
    cabinet = p["wooden_cabinet_1"].box
    assert cabinet[1] - cabinet[0] == pytest.approx([0.255, 0.221, 0.218], abs=0.01)
    assert np.asarray(p["akita_black_bowl_1"].to_dict()["box"]).shape == (2, 3)


def test_positions_are_reported_in_the_robot_base_frame_of_the_kitchen_scenes(fresh: LiberoSession):
    """LIBERO's living room mounts the robot 49 cm lower and 15 cm further forward than its kitchen and
    tabletop scenes (sim/frame.py): reported in the base frame, the arm starts at the same grip-site
    position, the table stands at kitchen height, and the scene's map moves with the objects."""
    from lab.expert.scene import SceneTruth

    kitchen = fresh.observe()
    assert np.allclose(fresh.ground_truth()["frame_offset"], 0.0)  # nothing changes where the base is the reference
    living = create_session(get_task("libero_10", 1), seed=0)  # LIVING_ROOM_SCENE2: ... cream cheese box and butter
    try:
        obs = living.reset(seed=0)
        raw = living.ground_truth()
        off = raw["frame_offset"]
        assert np.allclose(off, [-0.15, 0.0, 0.492], atol=1e-3)
        assert np.allclose(obs.robot_state[7:10], kitchen.robot_state[7:10], atol=0.01)
        cheese = obs.perception["cream_cheese_1"].position
        assert 0.90 < cheese[2] < 0.95  # on the table, at kitchen-table height
        bid = raw["model"].body(living._env.objects_dict["cream_cheese_1"].root_body).id
        assert np.allclose(SceneTruth(raw).at(raw["data"].xpos[bid]), cheese, atol=0.02)  # the expert's frame too
        sites = living.region_positions()
        basket = obs.perception["basket_1"].position
        assert np.linalg.norm(sites["basket_1_contain_region"][:2] - basket[:2]) < 0.05
    finally:
        living.close()
