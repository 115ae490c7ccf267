"""What stands where a drawer comes out is set aside before the drawer opens (agent.planning.clear_sweeps).

The geometry is libero_goal's kitchen as describe_scene reports it: the wooden cabinet's top drawer opens
toward +y, 16 cm past the cabinet's front, over where the black bowl stands.
"""

from __future__ import annotations

from agent.grounding import ground, scene_from_description
from agent.parsing import parse
from agent.planning import clear_sweeps, expand_swaps

SWEEP = [[0.163, -0.127], [0.163, 0.035], [-0.092, 0.035], [-0.092, -0.127]]  # corner 0 -> 1: the way it opens
BOWL_BOX = [[-0.054, -0.054, 0.002], [0.053, 0.053, 0.052]]
CHEESE_BOX = [[-0.041, -0.021, -0.009], [0.041, 0.021, 0.009]]


def kitchen(bowl=(-0.08, 0.014, 0.898), zones=None, cabinet_top=True, sweep=SWEEP):
    objects = [
        {"name": "akita_black_bowl_1", "position": list(bowl), "box": BOWL_BOX},
        {"name": "cream_cheese_1", "position": [-0.049, 0.148, 0.909], "box": CHEESE_BOX},
        {"name": "plate_1", "position": [0.035, -0.012, 0.902],
         "box": [[-0.068, -0.068, -0.003], [0.07, 0.069, 0.016]]},
        {"name": "wooden_cabinet_1", "position": [0.04, -0.234, 0.905],
         "box": [[-0.123, -0.109, 0.005], [0.131, 0.112, 0.223]]},
    ]
    drawer = {"name": "wooden_cabinet_1_top_region", "owner": "wooden_cabinet_1", "state": "closed",
              "position": [0.036, -0.245, 1.091], **({"sweep": sweep} if sweep else {})}
    regions = [drawer]
    if cabinet_top:
        regions.append({"name": "wooden_cabinet_1_top_side", "owner": "wooden_cabinet_1",
                        "position": [0.036, -0.25, 1.127]})
    if zones is None:
        zones = {"main_table_zone_4": (0.05, -0.02),  # under the plate, in the sweep
                 "main_table_zone_6": (-0.05, 0.13)}  # where the cheese stands
    for name, xy in zones.items():
        regions.append({"name": name, "owner": "", "position": [*xy, 0.895]})
    return scene_from_description({"objects": objects, "regions": regions})


def plan(instruction, sc):
    grounded, notes = clear_sweeps(ground(expand_swaps(parse(instruction), sc), sc), sc)
    return [(g.skill, g.obj, g.target) for g in grounded], notes


def test_the_bowl_under_the_drawers_sweep_goes_to_the_cabinets_top_before_the_drawer_opens():
    steps, notes = plan("open the top drawer of the cabinet and put the bowl inside", kitchen())
    assert steps == [("pick_place_on", "akita_black_bowl_1", "wooden_cabinet_1_top_side"),
                     ("open", "wooden_cabinet_1_top_region", None),
                     ("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region")]
    assert notes == [{"object": "akita_black_bowl_1", "spot": "wooden_cabinet_1_top_side",
                      "drawer": "wooden_cabinet_1_top_region"}]


def test_a_drawer_opened_as_a_prerequisite_is_cleared_too():
    steps, _ = plan("put the black bowl in the top drawer of the cabinet", kitchen())
    assert steps[0] == ("pick_place_on", "akita_black_bowl_1", "wooden_cabinet_1_top_side")
    assert steps[1:] == [("open", "wooden_cabinet_1_top_region", None),
                         ("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region")]


def test_the_spot_is_a_free_one_out_of_the_sweep_nearest_where_the_object_goes_next():
    zones = {"main_table_zone_4": (0.05, -0.02),  # in the sweep
             "main_table_zone_6": (-0.05, 0.13),  # the cheese stands there
             "main_table_zone_7": (-0.18, -0.03),  # free, out of the sweep, nearer the plate than the top
             "main_table_zone_8": (-0.30, 0.30)}  # free, farther from the plate
    steps, _ = plan("open the top drawer of the cabinet, then put the bowl on the plate", kitchen(zones=zones))
    assert steps[0] == ("pick_place_on", "akita_black_bowl_1", "main_table_zone_7")


def test_nothing_moves_when_the_bowl_stands_clear_of_the_sweep():
    steps, notes = plan("open the top drawer of the cabinet and put the bowl inside",
                        kitchen(bowl=(-0.25, 0.15, 0.898)))
    assert steps == [("open", "wooden_cabinet_1_top_region", None),
                     ("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region")]
    assert notes == []


def test_what_no_later_step_moves_stays_where_it_is():
    """The plate stands in the sweep too; the plan never moves it, so the plan does not either."""
    steps, _ = plan("open the top drawer of the cabinet", kitchen())
    assert steps == [("open", "wooden_cabinet_1_top_region", None)]


def test_an_object_on_the_cabinets_top_is_above_the_drawer_not_in_its_way():
    steps, _ = plan("open the top drawer of the cabinet and put the bowl inside",
                    kitchen(bowl=(0.04, -0.05, 1.13)))
    assert steps[0] == ("open", "wooden_cabinet_1_top_region", None)


def test_with_no_free_spot_or_no_sweep_the_plan_is_left_as_it_was():
    for sc in (kitchen(cabinet_top=False), kitchen(sweep=None)):
        steps, notes = plan("open the top drawer of the cabinet and put the bowl inside", sc)
        assert steps[0] == ("open", "wooden_cabinet_1_top_region", None) and notes == []
