"""Grounding parsed steps in crafted scenes (as the scene-description tool reports them)."""

import pytest

from agent.grounding import GroundingError, ground, scene_from_description
from agent.parsing import parse
from agent.planning import expand_swaps


def scene(objects, regions=()):
    return scene_from_description({
        "objects": [{"name": n, "position": p, **extra} for n, p, extra in objects],
        "regions": [{"name": n, "owner": o, **extra} for n, o, extra in regions],
    })


CABINET = [("wooden_cabinet_1_top_region", "wooden_cabinet_1", {"state": "closed"}),
           ("wooden_cabinet_1_middle_region", "wooden_cabinet_1", {"state": "closed"}),
           ("wooden_cabinet_1_top_side", "wooden_cabinet_1", {})]


def plan(instruction, sc):
    return [(g.skill, g.obj, g.target) for g in ground(expand_swaps(parse(instruction), sc), sc)]


def test_middle_bowl_goes_in_the_drawer_and_the_remaining_ones_on_the_plate():
    sc = scene([("akita_black_bowl_1", [0.0, 0.25, 0.9], {}), ("akita_black_bowl_2", [0.05, 0.02, 0.9], {}),
                ("akita_black_bowl_3", [0.0, -0.22, 0.9], {}), ("plate_1", [0.1, 0.1, 0.9], {}),
                ("wooden_cabinet_1", [-0.1, -0.35, 0.9], {})], CABINET)
    assert plan("Open the top drawer of the cabinet, place the middle bowl inside it, and place the remaining "
                "bowls on the plate.", sc) == [
        ("open", "wooden_cabinet_1_top_region", None),
        ("pick_place_in", "akita_black_bowl_2", "wooden_cabinet_1_top_region"),
        ("pick_place_on", "akita_black_bowl_1", "plate_1"),
        ("pick_place_on", "akita_black_bowl_3", "akita_black_bowl_1"),  # stacked: both cannot lie flat
    ]


def test_a_closed_drawer_is_opened_before_putting_into_it_and_the_drawer_means_that_one():
    sc = scene([("akita_black_bowl_1", [0.0, 0.1, 0.9], {}), ("ketchup_1", [0.1, 0.0, 0.9], {}),
                ("plate_1", [0.0, -0.1, 0.9], {}), ("wooden_cabinet_1", [-0.1, -0.35, 0.9], {})], CABINET)
    assert plan("Place the bowl in the top drawer, close the drawer, and place the ketchup on the plate.", sc) == [
        ("open", "wooden_cabinet_1_top_region", None),
        ("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region"),
        ("close", "wooden_cabinet_1_top_region", None),
        ("pick_place_on", "ketchup_1", "plate_1"),
    ]


def test_objects_are_told_apart_by_what_they_stand_on():
    sc = scene([("akita_black_bowl_1", [-0.1, -0.3, 1.1], {"on": "wooden_cabinet_1_top_side"}),
                ("akita_black_bowl_2", [0.1, 0.2, 0.95], {"on": "flat_stove_1_cook_region"}),
                ("glazed_rim_porcelain_ramekin_1", [0.0, 0.0, 0.9], {}), ("plate_1", [0.1, -0.1, 0.9], {}),
                ("cookies_1", [0.05, 0.1, 0.9], {}), ("flat_stove_1", [0.1, 0.2, 0.9], {}),
                ("wooden_cabinet_1", [-0.1, -0.3, 0.9], {})],
               CABINET + [("flat_stove_1_cook_region", "flat_stove_1", {})])
    assert plan("Stack the bowl on the cabinet onto the ramekin, place the bowl on the stove onto the plate, and "
                "place the cookies on the cabinet.", sc) == [
        ("pick_place_on", "akita_black_bowl_1", "glazed_rim_porcelain_ramekin_1"),
        ("pick_place_on", "akita_black_bowl_2", "plate_1"),
        ("pick_place_on", "cookies_1", "wooden_cabinet_1_top_side"),
    ]


def test_the_open_drawer_is_found_by_its_state():
    regions = [("wooden_cabinet_1_top_region", "wooden_cabinet_1", {"state": "open"}),
               ("wooden_cabinet_1_middle_region", "wooden_cabinet_1", {"state": "closed"})]
    sc = scene([("akita_black_bowl_1", [-0.1, -0.3, 0.95], {"inside": "wooden_cabinet_1_top_region"}),
                ("cookies_1", [0.1, 0.0, 0.9], {}), ("plate_1", [0.0, 0.1, 0.9], {}),
                ("wooden_cabinet_1", [-0.1, -0.3, 0.9], {})], regions)
    assert plan("Retrieve the Akita black bowl from the open top drawer of the wooden cabinet and place it on the "
                "plate, and place the cookies in the open drawer.", sc) == [
        ("pick_place_on", "akita_black_bowl_1", "plate_1"),
        ("pick_place_in", "cookies_1", "wooden_cabinet_1_top_region"),
    ]


def test_side_and_center_bowl():
    sc = scene([("akita_black_bowl_1", [0.0, 0.02, 0.9], {}), ("akita_black_bowl_2", [0.0, 0.28, 0.9], {}),
                ("plate_1", [0.1, -0.1, 0.9], {}), ("wooden_cabinet_1", [-0.1, -0.35, 0.9], {})], CABINET)
    assert plan("Place the side bowl on the cabinet, the center bowl on the plate.", sc) == [
        ("pick_place_on", "akita_black_bowl_2", "wooden_cabinet_1_top_side"),
        ("pick_place_on", "akita_black_bowl_1", "plate_1"),
    ]


def test_swap_goes_through_a_free_buffer_region_and_other_means_the_unmentioned_bowl():
    # LIBERO's left is -y
    regions = [("kitchen_table_left_bowl_init_region", "", {"position": [0.05, -0.17, 0.9]}),
               ("kitchen_table_popcorn_init_region", "", {"position": [0.01, 0.03, 0.9]}),
               ("kitchen_table_buffer_region", "", {"position": [0.15, 0.3, 0.9]})] + CABINET
    sc = scene([("akita_black_bowl_1", [0.05, -0.16, 0.9], {}), ("akita_black_bowl_2", [-0.17, 0.17, 0.9], {}),
                ("popcorn_1", [0.01, 0.02, 0.9], {}), ("wooden_cabinet_1", [-0.2, -0.4, 0.9], {})], regions)
    got = plan("Switch the position of the left bowl and popcorn, and collect the other bowl on the cabinet.", sc)
    assert got == [("pick_place_on", "akita_black_bowl_1", "kitchen_table_buffer_region"),
                   ("pick_place_on", "popcorn_1", "kitchen_table_left_bowl_init_region"),
                   ("pick_place_on", "akita_black_bowl_1", "kitchen_table_popcorn_init_region"),
                   ("pick_place_on", "akita_black_bowl_2", "wooden_cabinet_1_top_side")]


def test_swap_without_a_free_region_first_does_a_later_step_that_frees_one():
    regions = [("kitchen_table_left_bowl_init_region", "", {"position": [0.05, -0.17, 0.9]}),
               ("kitchen_table_popcorn_init_region", "", {"position": [0.01, 0.03, 0.9]}),
               ("kitchen_table_other_bowl_init_region", "", {"position": [-0.17, 0.17, 0.9]})] + CABINET
    sc = scene([("akita_black_bowl_1", [0.05, -0.16, 0.9], {}), ("akita_black_bowl_2", [-0.17, 0.17, 0.9], {}),
                ("popcorn_1", [0.01, 0.02, 0.9], {}), ("wooden_cabinet_1", [-0.2, -0.4, 0.9], {})], regions)
    got = plan("Switch the position of the left bowl and popcorn, and collect the other bowl on the cabinet.", sc)
    assert got == [("pick_place_on", "akita_black_bowl_2", "wooden_cabinet_1_top_side"),
                   ("pick_place_on", "akita_black_bowl_1", "kitchen_table_other_bowl_init_region"),
                   ("pick_place_on", "popcorn_1", "kitchen_table_left_bowl_init_region"),
                   ("pick_place_on", "akita_black_bowl_1", "kitchen_table_popcorn_init_region")]


def test_missing_object_is_a_clear_grounding_error():
    sc = scene([("plate_1", [0.0, 0.0, 0.9], {})])
    with pytest.raises(GroundingError, match="no 'the ketchup'"):
        plan("Put the ketchup on the plate.", sc)


def test_libero_10_phrasings_both_a_and_b_and_the_cabinet_made_of_something_else():
    """libero_10: "both the alphabet soup and the tomato sauce" are two objects, one of each; "the cabinet"
    of KITCHEN_SCENE4 is a white cabinet (the lexicon's default cabinet is wooden)."""
    sc = scene([("alphabet_soup_1", [0.0, 0.1, 0.9], {}), ("tomato_sauce_1", [0.1, 0.0, 0.9], {}),
                ("basket_1", [0.0, -0.2, 0.9], {})], [("basket_1_contain_region", "basket_1", {})])
    assert plan("put both the alphabet soup and the tomato sauce in the basket", sc) == [
        ("pick_place_in", "alphabet_soup_1", "basket_1_contain_region"),
        ("pick_place_in", "tomato_sauce_1", "basket_1_contain_region")]
    white = [("white_cabinet_1_top_region", "white_cabinet_1", {"state": "closed"}),
             ("white_cabinet_1_bottom_region", "white_cabinet_1", {"state": "closed"})]
    sc = scene([("akita_black_bowl_1", [0.0, 0.1, 0.9], {}), ("white_cabinet_1", [-0.1, -0.35, 0.9], {})], white)
    assert plan("put the black bowl in the bottom drawer of the cabinet and close it", sc) == [
        ("open", "white_cabinet_1_bottom_region", None),
        ("pick_place_in", "akita_black_bowl_1", "white_cabinet_1_bottom_region"),
        ("close", "white_cabinet_1_bottom_region", None)]


# libero_10's LIVING_ROOM_SCENE6 and libero_goal's stove, as their scenes report them (positions measured)
LIVING6 = scene([("chocolate_pudding_1", [-0.221, 0.079, 0.94], {}), ("plate_1", [0.023, -0.006, 0.93], {}),
                 ("porcelain_mug_1", [-0.233, -0.136, 0.93], {}), ("red_coffee_mug_1", [-0.349, 0.003, 0.93], {})],
                [(f"living_room_table_{n}_region", "", {"position": p}) for n, p in (
                    ("chocolate_pudding_init", [-0.2, 0.1, 0.9]), ("plate_init", [0.0, 0.0, 0.9]),
                    ("plate_left", [0.0, -0.1, 0.9]), ("plate_right", [0.0, 0.1, 0.9]),
                    ("porcelain_mug_init", [-0.25, -0.15, 0.9]), ("red_coffee_mug_init", [-0.35, 0.0, 0.9]))])


@pytest.mark.parametrize("instruction,target", [
    ("put the white mug on the plate and put the chocolate pudding to the right of the plate",
     "living_room_table_plate_right_region"),
    ("place the pudding on the left side of the plate", "living_room_table_plate_left_region"),
    ("set the chocolate pudding left of the dish", "living_room_table_plate_left_region"),
])
def test_a_placement_beside_something_goes_to_the_free_table_zone_on_that_side(instruction, target):
    got = plan(instruction, LIVING6)
    assert got[-1] == ("pick_place_on", "chocolate_pudding_1", target)
    if "mug" in instruction:
        assert got[0] == ("pick_place_on", "porcelain_mug_1", "plate_1")  # "on the plate" stays on it


def test_front_is_toward_the_camera_and_a_taken_zone_is_skipped():
    """libero_goal's "push the plate to the front of the stove": LIBERO's stove_front_region lies +x of the
    stove; the cream cheese's zone is on that side too, but the cream cheese stands on it."""
    sc = scene([("plate_1", [0.063, -0.008, 0.9], {}), ("flat_stove_1", [-0.404, 0.202, 0.9], {}),
                ("cream_cheese_1", [-0.063, 0.119, 0.91], {}), ("akita_black_bowl_1", [-0.091, -0.002, 0.9], {})],
               [(f"main_table_{n}_region", "", {"position": p}) for n, p in (
                   ("stove_front", [-0.05, 0.21, 0.9]), ("cream_cheese", [-0.05, 0.13, 0.9]),
                   ("plate", [0.05, -0.02, 0.9]), ("akita_black_bowl", [-0.09, 0.0, 0.9]))]
               + [("flat_stove_1_cook_region", "flat_stove_1", {"position": [-0.254, 0.202, 0.9]})])
    assert plan("push the plate to the front of the stove", sc) == [
        ("pick_place_on", "plate_1", "main_table_stove_front_region")]
    with pytest.raises(GroundingError, match="no free zone of the table's map behind 'the stove'"):
        plan("put the plate behind the stove", sc)


def test_subtask_phrases_name_a_fixture_top_as_a_top():
    from agent.grounding import subtask_phrase

    assert (
        subtask_phrase("pick_place_on", "wine_bottle_1", "wine_rack_1_top_region")
        == "put the wine bottle on the top of the wine rack"
    )
    assert subtask_phrase("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region") == (
        "put the black bowl in the top drawer of the cabinet")


def _box(w, h=0.05):
    return [[-w / 2, -w / 2, 0.0], [w / 2, w / 2, h]]


def test_two_bowls_on_one_object_are_stacked_largest_first_whatever_their_names():
    sc = scene([("akita_black_bowl_1", [0.0, 0.1, 0.9], {"box": _box(0.107)}),
                ("white_bowl_1", [0.0, -0.1, 0.9], {"box": _box(0.081)}), ("microwave_1", [-0.2, 0.3, 0.9], {})])
    assert plan("Place both bowls on the microwave and close the microwave.", sc)[:2] == [
        ("pick_place_on", "akita_black_bowl_1", "microwave_1"), ("pick_place_on", "white_bowl_1", "akita_black_bowl_1")]
    sc = scene([("akita_black_bowl_1", [0.0, 0.1, 0.9], {"box": _box(0.081)}),
                ("white_bowl_1", [0.0, -0.1, 0.9], {"box": _box(0.107)}), ("microwave_1", [-0.2, 0.3, 0.9], {})])
    assert plan("Place both bowls on the microwave.", sc)[0] == ("pick_place_on", "white_bowl_1", "microwave_1")
    assert plan("put the smaller bowl on the larger one", sc) == [
        ("pick_place_on", "akita_black_bowl_1", "white_bowl_1")]


BETWEEN = scene([("akita_black_bowl_1", [-0.05, 0.2, 0.9], {}), ("akita_black_bowl_2", [0.0, -0.1, 0.9], {}),
                 ("plate_1", [0.06, 0.2, 0.9], {}), ("glazed_rim_porcelain_ramekin_1", [-0.2, 0.2, 0.9], {}),
                 ("cookies_1", [0.08, -0.05, 0.91], {})])


@pytest.mark.parametrize("phrase,bowl", [
    ("the black bowl between the plate and the ramekin", "akita_black_bowl_1"),
    ("the black bowl next to the cookie box", "akita_black_bowl_2"),
    ("the black bowl beside the ramekin", "akita_black_bowl_1"),
    ("the black bowl from table center", "akita_black_bowl_2"),
])
def test_a_bowl_described_by_what_is_around_it(phrase, bowl):
    assert plan(f"pick up {phrase} and place it on the plate", BETWEEN) == [("pick_place_on", bowl, "plate_1")]


def test_a_phrase_that_still_fits_two_objects_is_an_error_naming_them():
    with pytest.raises(GroundingError, match="matches 2 objects .*akita_black_bowl_1, akita_black_bowl_2"):
        plan("put the black bowl on the plate", BETWEEN)


SHELF = scene([("black_book_1", [0.0, -0.1, 0.9], {}), ("yellow_book_1", [0.0, 0.1, 0.9], {}),
               ("yellow_book_2", [0.0, -0.3, 0.9], {}), ("wooden_two_layer_shelf_1", [-0.2, 0.3, 0.9], {})],
              [(f"wooden_two_layer_shelf_1_{s}", "wooden_two_layer_shelf_1", {}) for s in
               ("top_side", "top_region", "bottom_region")])


@pytest.mark.parametrize("instruction,step", [
    ("pick up the book on the right and place it under the cabinet shelf",
     ("pick_place_in", "yellow_book_1", "wooden_two_layer_shelf_1_bottom_region")),
    ("pick up the book in the middle and place it on the cabinet shelf",
     ("pick_place_in", "black_book_1", "wooden_two_layer_shelf_1_top_region")),
    ("pick up the book on the left and place it on top of the shelf",
     ("pick_place_on", "yellow_book_2", "wooden_two_layer_shelf_1_top_side")),
    ("put the black book on the cabinet", ("pick_place_on", "black_book_1", "wooden_two_layer_shelf_1_top_side")),
])
def test_a_shelf_unit_has_a_top_a_shelf_and_a_level_under_the_shelf(instruction, step):
    assert plan(instruction, SHELF) == [step]


def test_compartments_are_told_apart_by_where_they_are_not_by_their_names():
    # the regions' names swapped against their positions: the position decides
    regions = [("desk_caddy_1_left_contain_region", "desk_caddy_1", {"position": [-0.3, 0.0, 0.95]}),
               ("desk_caddy_1_right_contain_region", "desk_caddy_1", {"position": [-0.3, -0.29, 0.95]}),
               ("desk_caddy_1_front_contain_region", "desk_caddy_1", {"position": [-0.27, -0.14, 0.93]}),
               ("desk_caddy_1_back_contain_region", "desk_caddy_1", {"position": [-0.33, -0.14, 0.97]})]
    sc = scene([("black_book_1", [-0.1, 0.15, 0.88], {}), ("desk_caddy_1", [-0.3, -0.14, 0.89], {})], regions)
    assert plan("place the book in the left compartment of the caddy", sc) == [
        ("pick_place_in", "black_book_1", "desk_caddy_1_right_contain_region")]
    assert plan("put the book in the caddy's back compartment", sc) == [
        ("pick_place_in", "black_book_1", "desk_caddy_1_back_contain_region")]


def test_in_a_fixture_with_several_drawers_asks_which():
    sc = scene([("butter_1", [0.0, 0.1, 0.9], {}), ("wooden_cabinet_1", [-0.1, -0.35, 0.9], {})], CABINET)
    with pytest.raises(GroundingError, match="say which"):
        plan("put the butter in the cabinet", sc)
