"""The parser's grammar: clauses, arguments, noun phrases, antecedents, and refusals that name the word.

Sentences here are LIBERO's and roboharness_lh's own, and rewordings written for these tests; none is
taken from the test half of sim/human_paraphrases.yaml.
"""

import pytest

from agent.parsing import ParseError, parse


def summary(instruction):
    """(action, object categories or part, relation, destination categories or part) per step."""
    def np(n):
        if n is None:
            return None
        return (n.part, n.level) if n.part else tuple(sorted(n.categories))
    return [(s.action, np(s.obj), s.relation, np(s.dest)) for s in parse(instruction)]


BOWLS = ("akita_black_bowl", "white_bowl")


def test_lh01_open_then_the_middle_bowl_inside_it_then_the_remaining_ones():
    steps = parse("Open the top drawer of the cabinet, place the middle bowl inside it, and place the "
                  "remaining bowls on the plate.")
    assert [s.action for s in steps] == ["open", "place", "place"]
    assert (steps[0].obj.part, steps[0].obj.level) == ("drawer", "top")
    assert "wooden_cabinet" in steps[0].obj.owner.categories
    assert steps[1].relation == "in" and steps[1].dest == steps[0].obj  # "it" is the drawer
    assert steps[1].obj.modifiers == ("middle",)
    assert steps[2].obj.plural and steps[2].obj.remaining


def test_lh02_coordinated_objects_share_the_destination_and_finally_is_a_separator():
    assert summary("Place the butter and chocolate pudding in the pan, turn on the stove, and finally "
                   "place the pan on the stove.") == [
        ("place", ("butter",), "in", ("chefmate_8_frypan",)),
        ("place", ("chocolate_pudding",), "in", ("chefmate_8_frypan",)),
        ("turn_on", ("flat_stove",), None, None),
        ("place", ("chefmate_8_frypan",), "on", ("flat_stove",)),
    ]


def test_lh03_spatial_phrases_before_the_last_describe_the_object():
    steps = parse("Stack the bowl on the cabinet onto the ramekin, place the bowl on the stove onto the "
                  "plate, and place the cookies on the cabinet.")
    assert steps[0].obj.constraints[0].rel == "on"
    assert "wooden_cabinet" in steps[0].obj.constraints[0].refs[0].categories
    assert steps[0].dest.categories == ("glazed_rim_porcelain_ramekin",)
    assert steps[1].obj.constraints[0].refs[0].categories == ("flat_stove",) and steps[1].dest.category == "plate"
    assert not steps[2].obj.constraints


def test_lh06_taking_from_the_open_drawer_then_it():
    steps = parse("Place the ramekin on the stove, retrieve the Akita black bowl from the open top drawer of "
                  "the wooden cabinet and place it on the plate, and place the cookies in the open drawer.")
    assert [s.action for s in steps] == ["place", "place", "place"]
    rel = steps[1].obj.constraints[0]
    assert rel.rel == "from" and rel.refs[0].level == "top" and rel.refs[0].state == "open"
    assert steps[1].obj.categories == ("akita_black_bowl",) and steps[1].dest.category == "plate"
    assert steps[2].dest.state == "open" and steps[2].relation == "in"


def test_lh08_a_gathered_list_then_them():
    steps = parse("Collect the cookies, alphabet soup, cream cheese, and butter, and place them in the tray.")
    assert [s.obj.category for s in steps] == ["cookies", "alphabet_soup", "cream_cheese", "butter"]
    assert {s.dest.category for s in steps} == {"wooden_tray"}


def test_lh09_gapping_reuses_the_verb():
    steps = parse("Place the side bowl on the cabinet, the center bowl on the plate, and the ramekin on the stove.")
    assert [(s.obj.modifiers, s.dest.head) for s in steps] == [
        (("side",), "cabinet"), (("middle",), "plate"), ((), "stove")]


def test_lh10_swap_then_a_gathering_verb_with_its_place():
    steps = parse("Switch the position of the left bowl and popcorn, and collect the other bowl on the cabinet.")
    assert steps[0].action == "swap" and steps[0].obj.modifiers == ("left",) and steps[0].obj2.category == "popcorn"
    assert steps[1].action == "place" and steps[1].obj.remaining and steps[1].dest.head == "cabinet"


@pytest.mark.parametrize("text", [
    "pick up the black bowl on the cookie box and place it on the plate",
    "pick up the black bowl on the stove and place it on the plate",
    "take the black bowl off the ramekin and put it on the plate",
])
def test_after_a_verb_of_taking_a_spatial_phrase_describes_the_object(text):
    (step,) = parse(text)  # one placement, not two
    assert step.obj.constraints and step.dest.category == "plate"


def test_next_to_and_between_describe_and_move_nothing_else():
    (step,) = parse("pick up the black bowl next to the ramekin and place it on the plate")
    assert step.obj.constraints[0].rel == "next_to"
    (step,) = parse("pick up the black bowl between the plate and the ramekin and place it on the plate")
    rel = step.obj.constraints[0]
    assert rel.rel == "between" and [r.category for r in rel.refs] == ["plate", "glazed_rim_porcelain_ramekin"]


@pytest.mark.parametrize("text,mods", [
    ("put the butter at the back in the top drawer of the cabinet and close it", ("back",)),
    ("stack the black bowl at the front on the black bowl in the middle", ("front",)),
    ("pick up the book on the right and place it under the cabinet shelf", ("right",)),
    ("pick up the book in the middle and place it on the cabinet shelf", ("middle",)),
])
def test_post_nominal_positions(text, mods):
    assert parse(text)[0].obj.modifiers == mods


def test_the_destination_can_carry_its_own_position():
    (step,) = parse("stack the black bowl at the front on the black bowl in the middle")
    assert step.dest.modifiers == ("middle",)
    (step,) = parse("put the red mug on the plate on the right")
    assert step.dest.category == "plate" and step.dest.modifiers == ("right",)


def test_a_table_position_is_not_a_position_among_the_bowls():
    (step,) = parse("pick up the black bowl from table center and place it on the plate")
    assert step.obj.table == "middle" and not step.obj.modifiers
    (step,) = parse("take the bowl in the middle of the table and put it on the plate")
    assert step.obj.table == "middle"


@pytest.mark.parametrize("text,relation,part", [
    ("put the frying pan on the cabinet shelf", "on", ("shelf", None)),
    ("put the frying pan under the cabinet shelf", "under", ("shelf", None)),
    ("put the pan on the shelf of the cabinet", "on", ("shelf", None)),
    ("place the book in the back compartment of the caddy", "in", ("compartment", "back")),
    ("put the bowl in the cabinet's bottom drawer", "in", ("drawer", "bottom")),
    ("put the bowl on the top of the cabinet", "on", ("top", None)),
])
def test_parts_of_fixtures(text, relation, part):
    (step,) = parse(text)
    assert step.relation == relation and (step.dest.part, step.dest.level) == part


@pytest.mark.parametrize("text,expected", [
    ("turn on the stove and put the moka pot on it", [("turn_on", None), ("place", "flat_stove")]),
    ("put the frying pan on the stove and turn it on", [("place", "flat_stove"), ("turn_on", None)]),
    ("put the yellow and white mug in the microwave and close it", [("place", "microwave"), ("close", None)]),
    ("open the microwave, put the white bowl inside it and close it",
     [("open", None), ("place", "microwave"), ("close", None)]),
])
def test_pronouns_take_the_nearest_antecedent_that_fits_the_verb(text, expected):
    steps = parse(text)
    assert [(s.action, s.dest.category if s.dest else None) for s in steps] == expected
    if steps[-1].action in ("close", "turn_on"):
        assert steps[-1].obj.category in ("microwave", "flat_stove")  # not the mug, not the pan


def test_an_unknown_verb_is_refused_with_the_word_and_the_clause_not_inherited():
    with pytest.raises(ParseError) as err:
        parse("switch the stove on and then yeet the frying pan onto it")
    assert err.value.word == "yeet" and "yeet the frying pan" in err.value.clause


@pytest.mark.parametrize("text,word", [
    ("put the banana in the basket", "banana"),
    ("put the red bowl on the plate", "red"),
    ("put the bowl on the plate and then wiggle", "wiggle"),
    ("frobnicate the bowl onto the plate", "frobnicate"),  # an unknown verb opening the instruction
    ("please shimmy the mug into the basket", "shimmy"),
])
def test_an_unknown_word_is_named(text, word):
    with pytest.raises(ParseError) as err:
        parse(text)
    assert word in str(err.value) and err.value.clause
    assert err.value.word in (None, word)


@pytest.mark.parametrize("bad", ["", "Dance the tango.", "Place the butter.", "Open the spaceship.",
                                 "Don't touch the bowl.", "pick up the second bowl and put it on the plate"])
def test_unreadable_instructions_raise_a_clear_error(bad):
    with pytest.raises(ParseError):
        parse(bad)


@pytest.mark.parametrize("text,order", [
    ("After opening the top drawer, put the bowl in it.", ["open", "place"]),
    ("Put the bowl in the top drawer after opening it.", ["open", "place"]),
    ("Before turning on the stove, put the moka pot on it.", ["place", "turn_on"]),
    ("Put the moka pot on the stove before turning it on.", ["place", "turn_on"]),
    ("Once you have opened the middle drawer, place the ketchup inside.", ["open", "place"]),
    ("First grab the butter, then drop it into the basket.", ["place"]),
    ("Turn off the stove; then open the microwave.", ["turn_off", "open"]),
    ("Put the bowl onto the plate. Then turn on the stove.", ["place", "turn_on"]),
])
def test_sequencing(text, order):
    assert [s.action for s in parse(text)] == order


@pytest.mark.parametrize("text,expected", [
    ("The ketchup needs to be placed in the basket.", ("place", ("ketchup",), "in", ("basket",))),
    ("the bowl goes on the plate", ("place", BOWLS, "on", ("plate",))),
    ("I want the bowl moved to the plate.", ("place", BOWLS, "to", ("plate",))),
    ("I'd like the middle drawer opened, please.", ("open", ("drawer", "middle"), None, None)),
    ("Would you mind putting the milk in the basket?", ("place", ("milk",), "in", ("basket",))),
    ("Could you pick the cream cheese up and drop it in the tray for me?",
     ("place", ("cream_cheese",), "in", ("wooden_tray",))),
    ("pull the top drawer open", ("open", ("drawer", "top"), None, None)),
    ("push the bottom drawer shut", ("close", ("drawer", "bottom"), None, None)),
    ("switch the stove off", ("turn_off", ("flat_stove",), None, None)),
    ("get the butter into the basket", ("place", ("butter",), "in", ("basket",))),
])
def test_frames_passives_wishes_particles_and_directional_phrases(text, expected):
    assert summary(text) == [expected]


@pytest.mark.parametrize("text,category", [
    ("put the can of alphabet soup in the basket", "alphabet_soup"),
    ("put the orange juice carton in the basket", "orange_juice"),
    ("put the bottle of wine on the rack", "wine_bottle"),
    ("put the box of cookies on the plate", "cookies"),
    ("put the yellow-and-white mug on the plate", "white_yellow_mug"),
    ("put the white mug on the plate", "porcelain_mug"),
])
def test_packaging_and_colours(text, category):
    assert parse(text)[0].obj.categories == (category,)


def test_both_all_and_numbers():
    (step,) = parse("put both moka pots on the stove")
    assert step.obj.count == 2 and step.obj.plural
    steps = parse("put both the alphabet soup and the tomato sauce in the basket")
    assert [s.obj.category for s in steps] == ["alphabet_soup", "tomato_sauce"]
    assert all(s.obj.count is None for s in steps)  # "both" counted the conjuncts
    (step,) = parse("put all three bowls in the basket")
    assert step.obj.count == 3
    (step,) = parse("place each of the bowls in the tray")
    assert step.obj.count == -1


def test_them_after_stacking_is_the_stack():
    steps = parse("stack the left bowl on the right bowl and place them in the tray")
    assert steps[1].obj.stack and steps[1].obj.modifiers == ("right",)  # moved by its bottom bowl


def test_one_takes_the_head_of_the_parallel_phrase():
    steps = parse("put the white mug on the left plate, then put the yellow and white mug on the right one")
    assert steps[1].dest.category == "plate" and steps[1].dest.modifiers == ("right",)
    (step,) = parse("stack the smaller bowl on the larger one")
    assert step.dest.head == "bowl" and step.dest.modifiers == ("large",)


def test_states_said_after_the_noun():
    (step,) = parse("close the drawer which is open")
    assert step.obj.part == "drawer" and step.obj.state == "open"
