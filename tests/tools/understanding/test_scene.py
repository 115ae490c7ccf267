from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput
from sim.types import ObjectPose
from tools.understanding.scene import category_of, describe_scene, resolve


def _p(name: str, x: float, y: float, z: float = 0.90) -> tuple[str, ObjectPose]:
    return name, ObjectPose(name, np.array([x, y, z]), np.array([0.0, 0.0, 0.0, 1.0]))


def _three_bowls_scene():
    perception = dict([
        _p("akita_black_bowl_1", 0.0, -0.20), _p("akita_black_bowl_2", 0.0, 0.0), _p("akita_black_bowl_3", 0.01, 0.20),
        _p("plate_1", 0.15, -0.10, 0.89), _p("plate_2", 0.15, 0.10, 0.89),
        _p("cream_cheese_1", 0.151, 0.099, 0.92), _p("wooden_cabinet_1", 0.3, 0.3, 0.95),
    ])
    articulation = {"wooden_cabinet_1_top_level": -0.15, "wooden_cabinet_1_middle_level": 0.0,
                    "wooden_cabinet_1_bottom_level": -0.03, "flat_stove_1_button": 0.7}
    return describe_scene(perception, articulation, ["main_table_plate_region"])


def test_category_and_ordinal_labels_from_robot_view() -> None:
    assert category_of("akita_black_bowl_12") == "akita_black_bowl"
    scene = _three_bowls_scene()
    o = scene.objects
    assert o["akita_black_bowl_1"].lateral == "left"  # -y is left in LIBERO's convention
    assert o["akita_black_bowl_2"].lateral == "middle"
    assert o["akita_black_bowl_3"].lateral == "right"
    assert o["plate_1"].lateral == "left" and o["plate_2"].lateral == "right"
    assert o["akita_black_bowl_1"].depth is None  # all bowls at the same depth (within tolerance)
    assert ("akita_black_bowl_1", "left_of", "akita_black_bowl_2") in scene.relations


def test_on_and_in_relations_from_poses() -> None:
    scene = _three_bowls_scene()
    assert scene.objects["cream_cheese_1"].on == "plate_2"
    assert ("cream_cheese_1", "on", "plate_2") in scene.relations
    inside = describe_scene(dict([_p("akita_black_bowl_1", 0, 0), _p("butter_1", 0.01, 0.0, 0.93)]))
    assert inside.objects["butter_1"].inside == "akita_black_bowl_1"


def test_articulated_parts_open_closed_on() -> None:
    scene = _three_bowls_scene()
    states = {a.joint: a.state for a in scene.articulated}
    assert states == {"flat_stove_1_button": "on", "wooden_cabinet_1_bottom_level": "partly_open",
                      "wooden_cabinet_1_middle_level": "closed", "wooden_cabinet_1_top_level": "open"}
    regions = {r["name"]: r for r in scene.regions}
    assert regions["wooden_cabinet_1_top_region"]["state"] == "open"
    assert regions["wooden_cabinet_1_top_region"]["position"] == [0.3, 0.3, 0.95]
    assert "main_table_plate_region" in regions


@pytest.mark.parametrize(("expression", "exclude", "expected", "ambiguous"), [
    ("the middle bowl", (), ["akita_black_bowl_2"], False),
    ("the left bowl", (), ["akita_black_bowl_1"], False),
    ("the right plate", (), ["plate_2"], False),
    ("the side bowl", ("akita_black_bowl_1",), ["akita_black_bowl_3"], False),
    ("the side bowls", (), ["akita_black_bowl_1", "akita_black_bowl_3"], False),
    ("the remaining bowls", ("akita_black_bowl_2",), ["akita_black_bowl_1", "akita_black_bowl_3"], False),
    ("the already-open drawer", (), ["wooden_cabinet_1_top_region"], False),
    ("the closed drawer", (), ["wooden_cabinet_1_middle_region"], False),
    ("the cheese on the plate", (), ["cream_cheese_1"], False),
    ("the side bowl", (), ["akita_black_bowl_1", "akita_black_bowl_3"], True),
])
def test_referring_expressions_resolve(expression, exclude, expected, ambiguous) -> None:
    r = resolve(_three_bowls_scene(), expression, exclude)
    assert sorted(r.names) == expected and r.ambiguous is ambiguous


def test_depth_middle_when_objects_are_in_a_column() -> None:
    scene = describe_scene(dict([_p("bowl_1", -0.1, 0.0), _p("bowl_2", 0.0, 0.0), _p("bowl_3", 0.1, 0.01)]))
    assert resolve(scene, "the middle bowl").names == ["bowl_2"]
    assert resolve(scene, "the front bowl").names == ["bowl_3"]  # toward the agentview camera (+x)
    assert resolve(scene, "the back bowl").names == ["bowl_1"]  # nearest the robot


def test_unknown_expression_and_empty_perception_are_errors() -> None:
    with pytest.raises(InvalidInput, match="no object"):
        resolve(_three_bowls_scene(), "the purple elephant")
    with pytest.raises(InvalidInput):
        describe_scene({})


# LIBERO's own fixture models: a wooden cabinet drawer, a microwave door, the flat stove's knob.
_DRAWER = {"open": [-0.16, -0.14], "close": [0.0, 0.005]}
_DOOR = {"open": [-2.094, -1.3], "close": [-0.005, 0.0]}
_KNOB = {"turnon": [0.5, 2.1], "turnoff": [-0.005, 0.0]}


@pytest.mark.parametrize(("model", "value", "state"), [
    (_DRAWER, -0.16, "open"), (_DRAWER, -0.1367, "partly_open"), (_DRAWER, 0.0015, "closed"),
    (_DOOR, -1.33, "open"), (_DOOR, -0.4, "partly_open"), (_DOOR, -0.01, "partly_open"), (_DOOR, -0.002, "closed"),
    (_KNOB, 0.7, "on"), (_KNOB, 0.3, "partly_on"), (_KNOB, -0.01, "off"),
])
def test_a_part_is_labelled_by_its_fixtures_model(model, value, state) -> None:
    joint = {id(_DRAWER): "wooden_cabinet_1_top_level", id(_DOOR): "microwave_1_microjoint",
             id(_KNOB): "flat_stove_1_button"}[id(model)]
    scene = describe_scene(dict([_p("akita_black_bowl_1", 0, 0)]), {joint: value}, articulation_model={joint: model})
    (part,) = scene.articulated
    assert part.state == state


def test_a_drawer_pushed_short_of_open_still_reads_as_the_open_drawer() -> None:
    """lh01: a drawer opened to 16 cm and pushed back to 13.7 cm is not Open to LIBERO (past 14 cm), so
    the description says partly_open (the end-of-plan check redoes the opening); "the open drawer"
    still names it."""
    joint = "wooden_cabinet_1_top_level"
    scene = describe_scene(dict([_p("akita_black_bowl_1", 0, 0), _p("wooden_cabinet_1", 0.3, 0.3, 0.95)]),
                           {joint: -0.1367, "wooden_cabinet_1_middle_level": 0.0},
                           articulation_model={joint: _DRAWER, "wooden_cabinet_1_middle_level": _DRAWER})
    top = next(r for r in scene.regions if r["name"] == "wooden_cabinet_1_top_region")
    assert (top["state"], top["leaning"]) == ("partly_open", "open")
    assert resolve(scene, "the open drawer").names == ["wooden_cabinet_1_top_region"]


def test_each_object_carries_its_perceived_box_where_perception_gives_one() -> None:
    box = np.array([[-0.05, -0.05, -0.02], [0.05, 0.05, 0.04]])
    bowl = ObjectPose("white_bowl_1", np.array([0.0, 0.1, 0.9]), np.array([0.0, 0.0, 0.0, 1.0]), box=box)
    scene = describe_scene(dict([("white_bowl_1", bowl), _p("plate_1", 0.2, 0.0)]))
    assert scene.objects["white_bowl_1"].to_dict()["box"] == box.tolist()
    assert "box" not in scene.objects["plate_1"].to_dict()  # no shape perceived: no box claimed


_SLIDE = {"kind": "slide", "axis": [0.0, -1.0, 0.0], "limits": [-0.16, 0.01]}  # LIBERO's cabinet: opens to -0.16


def _cabinet(yaw: float = 0.0, front: float = 0.1) -> ObjectPose:
    quat = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
    return ObjectPose("wooden_cabinet_1", np.array([0.0, 0.0, 0.9]), quat,
                      box=np.array([[-0.1, -0.1, 0.0], [0.1, front, 0.22]]))


def _sweep(cabinet: ObjectPose, value: float = 0.0, geometry=_SLIDE) -> np.ndarray | None:
    joint = "wooden_cabinet_1_top_level"
    scene = describe_scene({"wooden_cabinet_1": cabinet}, {joint: value}, articulation_model={joint: _DRAWER},
                           articulation_geometry={joint: geometry})
    (part,) = scene.articulated
    region = next(r for r in scene.regions if r["name"] == "wooden_cabinet_1_top_region")
    assert region.get("sweep") == part.sweep
    return None if part.sweep is None else np.asarray(part.sweep)


def test_a_drawers_sweep_runs_from_its_fixtures_front_out_by_its_travel_as_wide_as_the_fixture() -> None:
    sweep = _sweep(_cabinet())
    np.testing.assert_allclose(sweep, [[0.1, 0.1], [0.1, 0.26], [-0.1, 0.26], [-0.1, 0.1]], atol=1e-4)
    # turned a quarter (its front now faces -x, its slide with it): the same rectangle, turned
    turned = _sweep(_cabinet(np.pi / 2), geometry={**_SLIDE, "axis": [1.0, 0.0, 0.0]})
    np.testing.assert_allclose(np.sort(turned, axis=0), np.sort([[-0.1, -0.1], [-0.26, -0.1], [-0.26, 0.1],
                                                                 [-0.1, 0.1]], axis=0), atol=1e-4)


def test_an_open_drawers_sweep_is_where_it_is_now_not_that_far_again() -> None:
    """Perception's box of a cabinet with its drawer out includes the drawer: the front is found by taking
    off what the drawer is out now."""
    np.testing.assert_allclose(_sweep(_cabinet(front=0.26), value=-0.16), _sweep(_cabinet()), atol=1e-4)


def test_no_sweep_without_a_slide_or_a_box() -> None:
    assert _sweep(_cabinet(), geometry={**_SLIDE, "kind": "hinge"}) is None
    assert _sweep(ObjectPose("wooden_cabinet_1", np.array([0.0, 0.0, 0.9]), np.array([0.0, 0.0, 0.0, 1.0]))) is None
    assert _sweep(_cabinet(), geometry={**_SLIDE, "axis": [0.0, 0.0, 1.0]}) is None  # it moves up: no footprint
