"""Domain extension learns a new type's grasp from other policies' successful rollouts (real SQLite
store): in the object's frame when the rollouts recorded the object's yaw, so that TAMP's grasp pose
for the object rotated elsewhere is the observed grasp rotated with it."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from core.errors import InvalidState, OutOfCompetence
from memory_store.records import NodeRecord, TrajectoryRecord
from policies import primitives as P
from policies.tamp.knowledge import OBJECTS_FILE, ObjectTable, ObjectType, apply_overlay
from tools.evolution.trigger import learn_grasp_from_memory


def _quat_yaw(yaw: float) -> list[float]:
    return [float(v) for v in Rotation.from_euler("z", yaw).as_quat()]


def _rollout(obj_yaw: float, local_offset: np.ndarray, local_grasp_yaw: float, *, with_quat: bool = True,
             policy: str = "bc_pickplace", success: bool = True, obj: str = "cookies_1") -> TrajectoryRecord:
    """A pick whose gripper closes at the given grasp, expressed in the frame of an object at obj_yaw."""
    obj_pos = np.array([0.05, -0.10, 0.90])
    c, s = np.cos(obj_yaw), np.sin(obj_yaw)
    d = np.array([c * local_offset[0] - s * local_offset[1], s * local_offset[0] + c * local_offset[1],
                  local_offset[2]])
    grip = P.top_down_pose(obj_pos + d, local_grasp_yaw + obj_yaw)
    state_far = np.concatenate([np.zeros(7), obj_pos + [0, 0, 0.2], grip.quat, [0.04, 0.04]])
    state_grip = np.concatenate([np.zeros(7), grip.pos, grip.quat, [0.04, 0.04]])
    first = {"step": 0, "obj_pos": [float(v) for v in obj_pos], "action": [0.0] * 6 + [-1.0]}
    if with_quat:
        first["obj_quat"] = _quat_yaw(obj_yaw)
    nodes = [
        NodeRecord("put the cookies in the tray", state_far, None, 0.0, first),
        NodeRecord("put the cookies in the tray", state_grip, None, 0.05, {"step": 1, "action": [0.0] * 6 + [1.0]}),
    ]
    return TrajectoryRecord(policy, "put the cookies in the tray", "pick_place_in", nodes, success,
                            {"scene": "lh08", "objects": [obj, "wooden_tray_1_contain_region"], "perturbation": "none"})


@pytest.fixture
def store(tmp_path):
    from memory_store.db import MemoryStore
    from memory_store.encoders import SceneCNNEncoder, shared_text_encoder

    return MemoryStore(tmp_path / "memory.sqlite", shared_text_encoder(), SceneCNNEncoder(), image_mode="none")


def test_a_grasp_learned_in_the_objects_frame_follows_the_object_to_a_new_yaw(store):
    local, local_yaw = np.array([0.0, -0.02, 0.004]), 0.3
    for yaw in (0.0, 0.4, -0.5):  # the box lay differently in each demonstration
        store.add_trajectory(_rollout(yaw, local, local_yaw))
    store.add_trajectory(_rollout(1.0, np.array([0.3, 0.3, 0.3]), 0.0, success=False))  # failures teach nothing
    store.add_trajectory(_rollout(1.0, np.array([0.3, 0.3, 0.3]), 0.0, policy="tamp"))  # nor TAMP's own
    spec = learn_grasp_from_memory(store, "cookies")
    assert spec["learned_from"] == 3 and spec["grasp"]["align_to_object"]
    np.testing.assert_allclose(spec["grasp"]["offset"], local, atol=1e-3)
    assert spec["grasp"]["yaw"] == pytest.approx(local_yaw, abs=1e-3)

    from policies.tamp.grasping import grasp_pose

    otype = ObjectType.model_validate({k: v for k, v in spec.items() if k != "learned_from"})
    here, new_yaw = np.array([0.1, 0.2, 0.9]), 1.1
    pose = grasp_pose(otype, here, np.array(_quat_yaw(new_yaw)))
    c, s = np.cos(new_yaw), np.sin(new_yaw)
    expected = here + [c * local[0] - s * local[1], s * local[0] + c * local[1], local[2]]
    np.testing.assert_allclose(pose.pos, expected, atol=2e-3)
    heading = np.arctan2(*pose.rotation.apply([1.0, 0.0, 0.0])[[1, 0]])
    assert np.cos(2 * (heading - np.pi / 2 - (local_yaw + new_yaw))) == pytest.approx(1.0, abs=1e-4)


def test_a_round_instance_gets_a_world_frame_grasp_with_turns_even_from_rollouts_of_one_layout(store):
    """lh09's rollouts all saw the ramekin at about one heading, so both frames agree; the ramekin in lh06
    stands against the cabinet, where only other sides of its rim can be reached. Its perceived box says it
    is round, so the grasp is a rim point to turn about it."""
    from tools.evolution.trigger import is_round

    for yaw in (0.0, 0.02, -0.01):
        store.add_trajectory(_rollout(yaw, np.array([0.0, -0.039, 0.033]), 0.0, obj="glazed_rim_porcelain_ramekin_1"))
    ramekin_box = [[-0.045, -0.044, 0.001], [0.045, 0.045, 0.043]]
    assert is_round(ramekin_box) and not is_round(KETCHUP_BOX)
    assert learn_grasp_from_memory(store, "glazed_rim_porcelain_ramekin")["grasp"]["align_to_object"]
    spec = learn_grasp_from_memory(store, "glazed_rim_porcelain_ramekin", round_object=True)
    assert not spec["grasp"]["align_to_object"] and len(spec["grasp"]["turns"]) > 1
    assert "round" in spec["description"]


def test_a_box_held_at_its_centre_keeps_the_objects_frame_whatever_its_yaw(store):
    """The cookies: held at the box's centre (offsets ~0 in every frame), the fingers across its short side,
    which only the object's frame keeps when the box lies otherwise."""
    world = np.array([0.003, 0.0, 0.004])  # a few mm off the centre, the same side of the table each time
    for yaw in (0.0, np.pi, 0.1):  # a box's perceived heading may be either end of it
        c, s = np.cos(-yaw), np.sin(-yaw)
        store.add_trajectory(
            _rollout(yaw, np.array([c * world[0] - s * world[1], s * world[0] + c * world[1], world[2]]), np.pi / 2)
        )
    spec = learn_grasp_from_memory(store, "cookies")
    assert spec["grasp"]["align_to_object"]
    assert np.cos(2 * (spec["grasp"]["yaw"] - np.pi / 2)) == pytest.approx(1.0, abs=1e-5)  # yaw and yaw + pi alike


def test_rollouts_without_the_objects_yaw_give_a_world_frame_grasp(store):
    store.add_trajectory(_rollout(0.0, np.array([0.0, -0.039, 0.033]), 0.0, with_quat=False))
    spec = learn_grasp_from_memory(store, "cookies")
    assert not spec["grasp"]["align_to_object"] and "world frame" in spec["description"]
    np.testing.assert_allclose(spec["grasp"]["offset"], [0.0, -0.039, 0.033], atol=1e-3)


def test_a_round_objects_grasp_stays_in_the_world_frame_when_its_yaw_orients_nothing(store):
    """A ramekin: the clone held its rim on the robot side (-x) whatever yaw perception gave the ramekin,
    so in the ramekin's frame the offsets scatter round a circle and in the world they agree."""
    world = np.array([-0.039, 0.0, 0.033])
    for yaw in (0.0, 1.2, -2.0, 2.6):
        c, s = np.cos(-yaw), np.sin(-yaw)
        local = np.array([c * world[0] - s * world[1], s * world[0] + c * world[1], world[2]])
        store.add_trajectory(_rollout(yaw, local, np.pi / 2 - yaw, obj="glazed_rim_porcelain_ramekin_1"))
    spec = learn_grasp_from_memory(store, "glazed_rim_porcelain_ramekin")
    assert not spec["grasp"]["align_to_object"] and "agree better" in spec["description"]
    assert spec["grasp"]["turns"][0] == 0.0 and len(spec["grasp"]["turns"]) > 1  # round: other sides are grasps too
    np.testing.assert_allclose(spec["grasp"]["offset"], world, atol=1e-3)


def test_nothing_to_learn_from_is_a_clear_invalid_state(store):
    store.add_trajectory(_rollout(0.0, np.zeros(3), 0.0, obj="ketchup_1"))
    with pytest.raises(InvalidState, match="nothing to learn the grasp from"):
        learn_grasp_from_memory(store, "cookies")


KETCHUP_BOX = [[-0.028, -0.019, -0.072], [0.029, 0.018, 0.073]]  # lh05's ketchup bottle, measured


def test_a_type_from_a_perceived_box_grasps_across_its_thin_side_near_the_top_and_turns_with_it():
    from policies.tamp.grasping import grasp_pose
    from tools.evolution.trigger import type_from_shape

    spec = type_from_shape("ketchup", KETCHUP_BOX, "ketchup_1")
    otype = ObjectType.model_validate({k: v for k, v in spec.items() if k != "learned_from"})
    assert otype.grasp.align_to_object and otype.grasp.yaw == 0.0  # fingers close along its 3.7 cm y side
    assert otype.grasp.offset[2] == pytest.approx(0.073 - 0.04)  # tall: 4 cm below the top
    assert otype.place.rest_height == pytest.approx(0.072) and otype.height == pytest.approx(0.073)
    pos = np.array([0.0, 0.1, 0.97])
    straight = grasp_pose(otype, pos, np.array(_quat_yaw(0.0)))
    turned = grasp_pose(otype, pos, np.array(_quat_yaw(np.pi / 2)))
    assert np.allclose(straight.pos[2], turned.pos[2])
    # the finger axis (grip-site x) lies along the object's y, world y at yaw 0 and world -x a quarter turn on
    assert abs(np.dot(straight.rotation.apply([1.0, 0, 0]), [0, 1, 0])) == pytest.approx(1.0, abs=1e-6)
    assert abs(np.dot(turned.rotation.apply([1.0, 0, 0]), [1, 0, 0])) == pytest.approx(1.0, abs=1e-6)


def test_a_box_wider_than_the_hand_both_ways_is_held_by_its_rim_when_round():
    from policies.tamp.grasping import grasp_pose
    from tools.evolution.trigger import type_from_shape

    # lh04's white bowl, 8.1 cm across: held like TAMP's own bowls, by the wall on the robot side
    spec = type_from_shape("white_bowl", [[-0.041, -0.041, 0.001], [0.04, 0.04, 0.035]], "white_bowl_1")
    otype = ObjectType.model_validate({k: v for k, v in spec.items() if k != "learned_from"})
    assert (
        not spec["stackable"]
        and not otype.grasp.align_to_object
        and otype.grasp.yaw == pytest.approx(np.pi / 2, abs=1e-4)
    )
    assert otype.grasp.offset == pytest.approx([-0.0345, -0.0005, 0.023])
    pos = np.array([0.0, 0.1, 0.97])
    for yaw in (0.0, 1.0):  # round: the perceived yaw moves nothing
        pose = grasp_pose(otype, pos, np.array(_quat_yaw(yaw)))
        assert pose.pos == pytest.approx(pos + [-0.0345, -0.0005, 0.023])
    with pytest.raises(InvalidState, match="degenerate"):
        type_from_shape("ketchup", [[0.0, 0.0, 0.0], [0.0, 0.02, 0.1]], "ketchup_1")


def test_a_wide_box_longer_one_way_is_held_by_the_wall_at_an_end_of_its_narrower_side():
    from policies.tamp.grasping import grasp_pose
    from tools.evolution.trigger import type_from_shape

    # LIBERO's porcelain mug as perceived: 9.6 cm of body along its y, 12.5 cm with the handle along its x
    box = [[-0.065, -0.049, 0.002], [0.06, 0.047, 0.108]]
    spec = type_from_shape("porcelain_mug", box, "porcelain_mug_1")
    otype = ObjectType.model_validate({k: v for k, v in spec.items() if k != "learned_from"})
    g = otype.grasp
    assert g.align_to_object and g.yaw == 0.0 and g.turns == (0.0, pytest.approx(np.pi, abs=1e-4))
    # the wall at the -y end of the body, 6.5 mm in, 1.2 cm below the top; not at the handle's ends (x)
    assert g.offset == pytest.approx([-0.0025, -0.049 + 0.0065, 0.108 - 0.012])
    pos = np.array([0.0, 0.1, 0.97])
    for yaw in (0.0, np.pi / 2):  # the grasp turns with the mug: the wall stays at its narrow side's end
        pose = grasp_pose(otype, pos, np.array(_quat_yaw(yaw)))
        c, s_ = np.cos(yaw), np.sin(yaw)
        axis = np.array([-s_, c, 0.0])  # the mug's y in the world
        assert np.dot(pose.pos - pos, axis) == pytest.approx(-0.0425, abs=1e-4)
        assert abs(np.dot(pose.rotation.apply([1.0, 0, 0]), axis)) == pytest.approx(1.0, abs=1e-6)
        far = grasp_pose(otype, pos, np.array(_quat_yaw(yaw)), turn=np.pi)
        assert np.dot(far.pos - pos, axis) == pytest.approx(0.0425, abs=1e-4)
    # narrower along x, the long side along y reaching only 1.6 cm past the body: the wall at the -x end
    tub = type_from_shape("tub", [[-0.05, -0.066, 0.0], [0.05, 0.06, 0.05]], "tub_1")
    assert tub["grasp"]["yaw"] == pytest.approx(np.pi / 2, abs=1e-4)
    assert tub["grasp"]["offset"][:2] == pytest.approx([-0.05 + 0.0065, -0.003])


def test_a_wide_box_with_one_end_reaching_past_its_body_is_held_by_that_appendage():
    from policies.tamp.grasping import grasp_pose
    from tools.evolution.trigger import type_from_shape

    # LIBERO's moka pot as perceived: an 8.1 cm body about its origin, the handle reaching to +9.1 cm along
    # its y, the spout to -5.6 cm, a lid knob on top
    spec = type_from_shape("moka_pot", [[-0.041, -0.056, -0.066], [0.041, 0.091, 0.086]], "moka_pot_1")
    otype = ObjectType.model_validate({k: v for k, v in spec.items() if k != "learned_from"})
    g = otype.grasp
    assert "appendage" in spec["description"] and g.align_to_object and g.turns == (0.0,)
    assert g.yaw == pytest.approx(np.pi / 2, abs=1e-4)  # fingers separate along the pot's x, across the handle
    # the handle's middle, between the body's half width (4.1 cm) and its end; 4 cm below the top (tall)
    assert g.offset == pytest.approx([0.0, 0.041 + 0.05 / 2, 0.086 - 0.04], abs=1e-4)
    assert spec["place"]["rest_height"] == pytest.approx(0.066)
    pos = np.array([0.0, 0.1, 0.97])
    turned = grasp_pose(otype, pos, np.array(_quat_yaw(np.pi)))  # turned round: the handle is on the other side
    assert turned.pos[:2] == pytest.approx([0.0, 0.1 - 0.066], abs=1e-4)
    # a pan's handle along its x; a box with such a reach at both ends may be held at either
    pan = type_from_shape("frypan", [[-0.097, -0.103, 0.001], [0.259, 0.101, 0.059]], "chefmate_8_frypan_1")
    assert pan["grasp"]["yaw"] == 0.0 and pan["grasp"]["turns"] == [0.0]
    assert pan["grasp"]["offset"][:2] == pytest.approx([0.102 + 0.157 / 2, -0.001], abs=1e-4)
    both = type_from_shape("dumbbell", [[-0.15, -0.04, 0.0], [0.15, 0.04, 0.05]], "dumbbell_1")
    assert both["grasp"]["turns"] == [0.0, pytest.approx(np.pi, abs=1e-4)]
    assert both["grasp"]["offset"][:2] == pytest.approx([0.095, 0.0])


def test_as_a_support_a_wide_object_is_stackable_but_never_graspable():
    from policies.tamp.problem import build_scene, goal_for
    from sim.subtasks import Subtask
    from sim.types import ObjectPose
    from tools.evolution.trigger import type_from_shape

    box = [[-0.0445, -0.0445, 0.0], [0.0445, 0.0445, 0.0427]]  # LIBERO's ramekin, as perceived
    spec = type_from_shape("glazed_rim_porcelain_ramekin", box, "glazed_rim_porcelain_ramekin_1", support=True)
    assert spec["grasp"] is None and spec["stackable"] and spec["support_height"] == pytest.approx(0.0427)
    narrow = type_from_shape("ketchup", KETCHUP_BOX, "ketchup_1", support=True)
    assert narrow["grasp"] is not None and narrow["stackable"]  # fits the hand: both roles
    raw = yaml.safe_load(OBJECTS_FILE.read_text())
    table = ObjectTable.model_validate(apply_overlay(raw, {"objects": {"glazed_rim_porcelain_ramekin": spec}}))
    q = np.array([0.0, 0.0, 0.0, 1.0])
    perception = {n: ObjectPose(n, np.array(p), q) for n, p in (("akita_black_bowl_1", (-0.1, 0.1, 0.90)),
                                                               ("glazed_rim_porcelain_ramekin_1", (0.0, -0.1, 0.90)))}
    scene = build_scene(perception, {}, None, table)
    assert ("stackable", "glazed_rim_porcelain_ramekin_1") in scene.facts
    assert ("graspable", "glazed_rim_porcelain_ramekin_1") not in scene.facts
    assert goal_for(Subtask("pick_place_on", "akita_black_bowl_1", "glazed_rim_porcelain_ramekin_1"), scene) == \
        [("on", "akita_black_bowl_1", "glazed_rim_porcelain_ramekin_1")]
    with pytest.raises(OutOfCompetence, match="only as a support"):
        goal_for(Subtask("pick_place_on", "glazed_rim_porcelain_ramekin_1", "main_table_table"), scene)


def test_a_container_becomes_a_receptacle_over_its_interior_released_above_its_rim():
    from policies.tamp.knowledge import FixtureType
    from policies.tamp.problem import build_scene, goal_for
    from sim.subtasks import Subtask
    from sim.types import ObjectPose
    from tools.evolution.trigger import receptacle_from_shape

    tray_box = [[-0.142, -0.088, -0.001], [0.156, 0.079, 0.082]]  # lh08's wooden tray, as perceived
    spec = receptacle_from_shape("wooden_tray", tray_box, "wooden_tray_1", "contain_region")
    region = FixtureType.model_validate({k: v for k, v in spec.items() if k != "learned_from"}).regions[
        "contain_region"
    ]
    assert region.kind == "receptacle" and region.offset[2] == pytest.approx(0.092)
    assert region.half_size == pytest.approx((0.134, 0.0685), abs=1e-3)
    with pytest.raises(InvalidState, match="too small"):
        receptacle_from_shape("cup", [[-0.03, -0.03, 0.0], [0.03, 0.03, 0.1]], "cup_1", "contain_region")
    q = np.array([0.0, 0.0, 0.0, 1.0])
    perception = {n: ObjectPose(n, np.array(p), q) for n, p in (("cream_cheese_1", (-0.1, 0.1, 0.90)),
                                                               ("alphabet_soup_1", (-0.1, -0.1, 0.93)),
                                                               ("wooden_tray_1", (0.0, 0.0, 0.90)))}
    into = Subtask("pick_place_in", "alphabet_soup_1", "wooden_tray_1_contain_region")
    shipped = ObjectTable.model_validate(yaml.safe_load(OBJECTS_FILE.read_text()))
    with pytest.raises(OutOfCompetence, match="not a known receptacle"):  # the container is named before the soup
        goal_for(into, build_scene(perception, {}, None, shipped))
    raw = apply_overlay(yaml.safe_load(OBJECTS_FILE.read_text()), {"fixtures": {"wooden_tray": spec}})
    scene = build_scene(perception, {}, None, ObjectTable.model_validate(raw))
    assert "wooden_tray_1_contain_region" in scene.regions and "wooden_tray_1" not in scene.movables
    assert goal_for(Subtask("pick_place_in", "cream_cheese_1", into.target), scene) == \
        [("in", "cream_cheese_1", "wooden_tray_1_contain_region")]
    with pytest.raises(OutOfCompetence, match="not in the known object set"):  # then the soup
        goal_for(into, scene)


def test_a_grasp_for_a_type_known_as_a_support_keeps_it_a_support():
    """lh03 adds the ramekin as a support (no grasp); lh06 asks TAMP to carry it: the object type that adds
    the rim grasp keeps where things rest on it, so stacking onto it still plans afterwards."""
    from tools.evolution.tools import _keeping_support
    from tools.evolution.trigger import type_from_shape

    box = [[-0.0445, -0.0445, 0.0], [0.0445, 0.0445, 0.0427]]
    name, inst = "glazed_rim_porcelain_ramekin", "glazed_rim_porcelain_ramekin_1"
    support = type_from_shape(name, box, inst, support=True)
    carried = _keeping_support({"objects": {name: support}}, name, type_from_shape(name, box, inst))
    assert carried["grasp"] is not None and carried["grasp"]["yaw"] == pytest.approx(np.pi / 2, abs=1e-4)
    assert carried["stackable"] and carried["support_height"] == support["support_height"]
    fresh = type_from_shape(name, box, inst)
    assert _keeping_support({"objects": {}}, name, fresh) == fresh  # nothing known: the spec as derived


def test_a_region_on_a_fixture_becomes_a_surface_where_the_map_puts_it_over_the_perceived_box():
    from policies.tamp.knowledge import FixtureType
    from tools.evolution.trigger import surface_from_shape

    # libero_90's white cabinet, turned half round, its top_side 1 cm behind its centre and at its top
    box = [[-0.12, -0.11, 0.0], [0.13, 0.11, 0.224]]
    origin, quat = np.array([0.0, -0.25, 0.905]), np.array(_quat_yaw(np.pi))
    spec = surface_from_shape("white_cabinet", box, origin, quat, "white_cabinet_1", "top_side",
                              origin + [0.0, 0.01, 0.223])
    fixture = FixtureType.model_validate({k: v for k, v in spec.items() if k != "learned_from"})
    top = fixture.regions["top_side"]
    assert top.kind == "surface" and top.offset == pytest.approx((0.0, -0.01, 0.223), abs=1e-4)
    # as wide as the box allows around it (the nearer edge, less 2 cm), and the box is the body to clear
    assert top.half_size == pytest.approx((0.10, 0.08), abs=1e-4)
    assert fixture.body is not None and fixture.body.top == pytest.approx(0.224)
    with pytest.raises(InvalidState, match="not on the perceived box"):  # a region off the box is no top of it
        surface_from_shape("white_cabinet", box, origin, quat, "white_cabinet_1", "top_side", origin + [0.3, 0, 0.2])


def test_a_container_the_map_shows_compartments_of_gets_one_region_each_bounded_by_its_neighbours():
    """A desk caddy (STUDY scenes): the scene's map places four regions of it; each becomes a compartment
    centred there, reaching to the box's walls or halfway to the next one. A book 2.9 cm thick fits the
    narrow back one only lengthwise (policies/tamp/fitting.py)."""
    from policies.tamp.knowledge import FixtureType
    from tools.evolution.trigger import receptacle_from_shape

    box = [[-0.0755, -0.2169, 0.0014], [0.0755, 0.2169, 0.1683]]
    origin, turned = [-0.301, -0.142, 0.887], [0.0, 0.0, 1.0, 0.0]  # turned half round about the vertical
    compartments = {"back_contain_region": [-0.334, -0.142, 0.973], "front_contain_region": [-0.27, -0.142, 0.928],
                    "left_contain_region": [-0.307, -0.288, 0.953], "right_contain_region": [-0.307, 0.001, 0.953]}
    spec = receptacle_from_shape("desk_caddy", box, "desk_caddy_1", "back_contain_region", compartments, origin, turned)
    regions = FixtureType.model_validate({k: v for k, v in spec.items() if k != "learned_from"}).regions
    assert sorted(regions) == sorted(compartments)
    back, left = regions["back_contain_region"], regions["left_contain_region"]
    assert back.offset[:2] == pytest.approx((0.033, 0.0), abs=1e-3)  # 3.3 cm behind the middle, in its frame
    assert back.half_size == pytest.approx((0.0245, 0.064), abs=1e-3)  # halfway to the front one, less a wall
    assert left.offset[:2] == pytest.approx((0.006, 0.146), abs=1e-3)
    assert left.half_size[1] < 0.06  # the box's end wall bounds it there
    assert back.offset[2] == pytest.approx(0.1783, abs=1e-3)  # released above the rim, like any container
    one = receptacle_from_shape("desk_caddy", box, "desk_caddy_1", "back_contain_region",
                                {"back_contain_region": compartments["back_contain_region"]}, origin, turned)
    assert one["regions"]["back_contain_region"]["half_size"] == pytest.approx([0.0605, 0.2019], abs=1e-3)
    with pytest.raises(InvalidState, match="not among the regions"):
        receptacle_from_shape("desk_caddy", box, "desk_caddy_1", "top_region", compartments, origin, turned)


CABINET_REGIONS = ("top_side", "top_region", "middle_region", "bottom_region")
CABINET_JOINTS = ("top_level", "middle_level", "bottom_level")


def test_a_fixture_shaped_like_a_known_one_gets_its_model_drawers_and_all():
    """LIBERO's white cabinet (libero_10's scene 4, its bottom drawer open: the box reaches 15 cm further
    out that way) has the wooden cabinet's carcass, regions and joints: TAMP types it as one."""
    from policies.tamp.knowledge import default_object_table
    from tools.evolution.trigger import fixture_like

    fixtures = default_object_table().fixtures
    white = [[-0.123, -0.255, 0.005], [0.131, 0.112, 0.223]]  # perceived there, origin-relative
    like = fixture_like(fixtures, white, "white_cabinet_1", CABINET_REGIONS, CABINET_JOINTS)
    assert like is not None and like[0] == "wooden_cabinet"
    table = ObjectTable.model_validate(apply_overlay(yaml.safe_load(OBJECTS_FILE.read_text()),
                                                     {"objects": {}, "fixtures": {"white_cabinet": like[1]}}))
    drawer = table.fixtures["white_cabinet"].regions["bottom_region"]
    assert drawer.joint == "bottom_level" and drawer.slide == (0.0, 1.0, 0.0)
    # a box that reaches out on a side no drawer opens toward, another height, other joints: not that cabinet
    assert fixture_like(fixtures, [[-0.123, -0.109, 0.005], [0.131, 0.26, 0.223]], "c_1", CABINET_REGIONS,
                        CABINET_JOINTS) is None
    assert fixture_like(fixtures, [[-0.123, -0.109, 0.005], [0.131, 0.112, 0.30]], "c_1", CABINET_REGIONS,
                        CABINET_JOINTS) is None
    assert fixture_like(fixtures, white, "c_1", CABINET_REGIONS, ("top_level", "bottom_level")) is None
    assert fixture_like(fixtures, white, "c_1", ("top_region",), CABINET_JOINTS) is None
