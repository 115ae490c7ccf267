"""The parser on the ten suite sentences, and on instructions that appear in no suite."""

import pytest

from agent.parsing import ParseError, parse


def summary(instruction):
    out = []
    for s in parse(instruction):
        obj = (s.obj.category, s.obj.part, tuple(s.obj.modifiers))
        dest = (s.dest.category, s.dest.part) if s.dest else None
        out.append((s.action, obj, s.relation, dest))
    return out


def test_class1_open_then_middle_bowl_inside_it_then_remaining():
    steps = parse("Open the top drawer of the cabinet, place the middle bowl inside it, and place the "
                  "remaining bowls on the plate.")
    assert [s.action for s in steps] == ["open", "place", "place"]
    assert steps[0].obj.part == "top"
    assert steps[1].relation == "in" and steps[1].dest.part == "top"  # "it" = the drawer
    assert steps[1].obj.modifiers == ("middle",)
    assert steps[2].obj.plural and "remaining" in steps[2].obj.modifiers


def test_class2_coordinated_objects_and_finally():
    assert summary("Place the butter and chocolate pudding in the pan, turn on the stove, and finally "
                   "place the pan on the stove.") == [
        ("place", ("butter", None, ()), "in", ("chefmate_8_frypan", None)),
        ("place", ("chocolate_pudding", None, ()), "in", ("chefmate_8_frypan", None)),
        ("turn_on", ("flat_stove", None, ()), None, None),
        ("place", ("chefmate_8_frypan", None, ()), "on", ("flat_stove", None)),
    ]


def test_class3_reduced_relatives_describe_the_object_last_preposition_is_the_goal():
    steps = parse("Stack the bowl on the cabinet onto the ramekin, place the bowl on the stove onto the "
                  "plate, and place the cookies on the cabinet.")
    assert steps[0].obj.constraints[0][0] == "on" and steps[0].obj.constraints[0][1].category == "wooden_cabinet"
    assert steps[0].dest.category == "glazed_rim_porcelain_ramekin"
    assert steps[1].obj.constraints[0][1].category == "flat_stove" and steps[1].dest.category == "plate"
    assert steps[2].dest.category == "wooden_cabinet" and not steps[2].obj.constraints


def test_class6_fetch_from_open_drawer_then_it():
    steps = parse("Place the ramekin on the stove, retrieve the Akita black bowl from the open top drawer of "
                  "the wooden cabinet and place it on the plate, and place the cookies in the open drawer.")
    assert [s.action for s in steps] == ["place", "place", "place"]
    rel, src = steps[1].obj.constraints[0]
    assert rel == "in" and src.part == "top" and src.state == "open"
    assert steps[1].dest.category == "plate"
    assert steps[2].dest.state == "open" and steps[2].relation == "in"


def test_class8_collect_list_then_them():
    steps = parse("Collect the cookies, alphabet soup, cream cheese, and butter, and place them in the tray.")
    assert [s.obj.category for s in steps] == ["cookies", "alphabet_soup", "cream_cheese", "butter"]
    assert {s.dest.category for s in steps} == {"wooden_tray"}


def test_class9_gapping_reuses_the_verb():
    steps = parse("Place the side bowl on the cabinet, the center bowl on the plate, and the ramekin on the stove.")
    assert [(s.obj.modifiers, s.dest.category) for s in steps] == [
        (("side",), "wooden_cabinet"), (("middle",), "plate"), ((), "flat_stove")]


def test_class10_swap():
    steps = parse("Switch the position of the left bowl and popcorn, and collect the other bowl on the cabinet.")
    assert steps[0].action == "swap" and steps[0].obj.modifiers == ("left",)
    assert steps[0].obj2.category == "popcorn"
    assert steps[1].obj.modifiers == ("other",) and steps[1].dest.category == "wooden_cabinet"


@pytest.mark.parametrize("instruction,expected", [
    # reordered by "after": the stove is turned on second; "it" points forward to the stove
    ("Turn the stove on after putting the frying pan on it.",
     [("place", "chefmate_8_frypan", "flat_stove"), ("turn_on", "flat_stove", None)]),
    ("Shut the microwave, then put the ketchup onto the dish.",
     [("close", "microwave", None), ("place", "ketchup", "plate")]),
    ("Put the cream cheese into the basket and switch off the stove.",
     [("place", "cream_cheese", "basket"), ("turn_off", "flat_stove", None)]),
    ("Open the bottom drawer and put the butter inside it, then close it.",
     [("open", "wooden_cabinet", None), ("place", "butter", "wooden_cabinet"), ("close", "wooden_cabinet", None)]),
    ("Move the wine bottle to the rack before turning on the burner.",
     [("place", "wine_bottle", "wine_rack"), ("turn_on", "flat_stove", None)]),
    ("Grab the popcorn and the soup and drop them on the tray.",
     [("place", "popcorn", "wooden_tray"), ("place", "alphabet_soup", "wooden_tray")]),
])
def test_instructions_in_no_suite(instruction, expected):
    got = [(s.action, s.obj.category, s.dest.category if s.dest else None) for s in parse(instruction)]
    assert got == expected


def test_paraphrased_particle_and_relative_clause():
    steps = parse("Please put the bowl that is on the stove onto the plate, then turn the stove off.")
    assert steps[0].obj.constraints[0][1].category == "flat_stove"
    assert steps[1].action == "turn_off"


@pytest.mark.parametrize("bad", ["", "Dance the tango.", "Place the butter.", "Open the spaceship."])
def test_unreadable_instructions_raise_a_clear_error(bad):
    with pytest.raises(ParseError):
        parse(bad)


def _signature(instruction):
    return [(s.action, s.obj.category, s.obj.part, s.obj.count, s.relation,
             s.dest.category if s.dest else None, s.dest.part if s.dest else None) for s in parse(instruction)]


@pytest.mark.parametrize("suite", ["libero_goal", "roboharness_lh", "libero_10"])
def test_language_perturbation_paraphrases_parse_to_the_same_steps_as_the_original(suite):
    """The perturbation suite's `language` category (sim.paraphrase: synonyms, conversational frames,
    restructuring) at four severities x 15 seeds: the plan must not change with the wording."""
    from sim.paraphrase import paraphrase
    from sim.suites import list_tasks

    checked = 0
    for task in list_tasks(suite):
        try:
            reference = _signature(task.instruction)
        except ParseError:
            continue  # an instruction the parser cannot read at all is tested elsewhere
        for severity in (0.3, 0.5, 0.8, 1.0):
            for seed in range(15):
                text = paraphrase(task.instruction, severity, seed)
                assert _signature(text) == reference, text
                checked += 1
    assert checked >= 300


@pytest.mark.parametrize("text, expected", [
    ("open the top drawer and put the bowl inside",
     [("open", "wooden_cabinet", "top", None, None, None, None),
      ("place", "bowl", None, None, "in", "wooden_cabinet", "top")]),
    ("could you slide open the cupboard's middle drawer for me?",
     [("open", "wooden_cabinet", "middle", None, None, None, None)]),
    ("the goal: turn the heat on for the cooktop",
     [("turn_on", "flat_stove", None, None, None, None, None)]),
    ("put both moka pots on the stove", [("place", "moka_pot", None, 2, "on", "flat_stove", None)]),
    ("put the yellow and white mug in the microwave and close it",
     [("place", "white_yellow_mug", None, None, "in", "microwave", None),
      ("close", "microwave", None, None, None, None, None)]),
    ("lift up the book and place it in the back compartment of the caddy",
     [("place", "black_book", None, None, "in", "desk_caddy", None)]),
])
def test_frames_possessives_anaphora_and_multiword_objects(text, expected):
    assert _signature(text) == expected


@pytest.mark.parametrize("text,relation,obj,dest", [
    ("put the chocolate pudding to the right of the plate", "right_of", "chocolate_pudding", "plate"),
    ("push the plate to the front of the stove", "front_of", "plate", "flat_stove"),
    ("place the bowl in front of the microwave", "front_of", "bowl", "microwave"),
    ("set the ketchup next to the bowl on the plate", "on", "ketchup", "plate"),  # the last preposition wins
    ("move the mug behind the basket", "behind", "porcelain_mug", "basket"),
])
def test_placements_beside_a_reference_are_one_relation(text, relation, obj, dest):
    (step,) = parse(text)
    assert (step.action, step.relation, step.obj.category, step.dest.category) == ("place", relation, obj, dest)
