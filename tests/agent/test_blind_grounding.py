"""Grounding without the scene-description tool (the "no understanding" ablation): the agent knows only
start_session's object names. Fixture parts come from LIBERO's naming convention; a reference the
instruction alone does not settle is a seeded guess; what needs positions cannot be grounded."""

import random

import numpy as np
import pytest

from agent.blind import blind_scene
from agent.grounding import GroundingError, ground, opener_of
from agent.parsing import parse
from agent.planning import expand_swaps

NAMES = ["akita_black_bowl_1", "akita_black_bowl_2", "akita_black_bowl_3", "plate_1", "wooden_cabinet_1",
         "flat_stove_1", "microwave_1"]
LH01 = ("Open the top drawer of the cabinet, place the middle bowl inside it, and place the remaining bowls on "
        "the plate.")


def plan(instruction, seed=0, names=NAMES):
    sc = blind_scene(names)
    return [(g.skill, g.obj, g.target) for g in ground(expand_swaps(parse(instruction), sc), sc,
                                                       random.Random(seed))]


def test_a_blind_scene_has_the_names_and_the_fixture_parts_by_convention_and_nothing_perceived():
    sc = blind_scene(NAMES)
    assert sc.blind and set(sc.objects) == set(NAMES)
    assert all(np.isnan(o.position).all() and o.on is None and o.inside is None for o in sc.objects.values())
    assert {"wooden_cabinet_1_top_region", "wooden_cabinet_1_top_side", "flat_stove_1_cook_region",
            "microwave_1_heating_region"} <= set(sc.regions)
    assert sc.regions["wooden_cabinet_1_top_region"].kind == "drawer"
    assert all(r.state is None for r in sc.regions.values())
    # a drawer opens as itself, the microwave's inside through the microwave
    assert opener_of("wooden_cabinet_1_top_region", sc) == "wooden_cabinet_1_top_region"
    assert opener_of("microwave_1_heating_region", sc) == "microwave_1"


def test_the_middle_bowl_is_a_guess_that_varies_with_the_seed_and_the_remaining_ones_are_the_others():
    picks = set()
    for seed in range(12):
        steps = plan(LH01, seed)
        assert steps[0] == ("open", "wooden_cabinet_1_top_region", None)
        skill, middle, target = steps[1]
        assert (skill, target) == ("pick_place_in", "wooden_cabinet_1_top_region")
        rest = {s[1] for s in steps[2:]}
        assert rest == set(NAMES[:3]) - {middle}  # every bowl is placed once
        picks.add(middle)
    assert picks == set(NAMES[:3])  # uniform over the candidates: each is guessed for some seed
    assert plan(LH01, 3) == plan(LH01, 3)  # deterministic for a seed


def test_nothing_is_inserted_before_a_drawer_whose_state_is_unknown():
    steps = plan("put the bowl in the top drawer of the cabinet", names=["akita_black_bowl_1", "wooden_cabinet_1"])
    assert steps == [("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region")]


def test_a_relation_cannot_be_checked_so_a_bowl_on_the_stove_is_a_guess_too():
    picks = {plan("place the bowl on the stove onto the plate", seed)[0][1] for seed in range(12)}
    assert picks == set(NAMES[:3])


def test_what_needs_positions_cannot_be_grounded():
    with pytest.raises(GroundingError, match="no scene description"):
        plan("put the bowl to the right of the plate", names=["akita_black_bowl_1", "plate_1"])
    with pytest.raises(GroundingError, match="no scene description"):
        plan("switch the position of the left bowl and the plate")


def test_every_libero_and_lh_instruction_plans_from_names_alone_or_says_it_needs_positions():
    """The no_understanding ablation on the 140 instructions, with the object names their scenes have:
    only placements beside something and the swap, which need where things are, cannot be planned."""
    from lab.bench.language import load_snapshot

    refused = []
    for (_suite, task), entry in sorted(load_snapshot().items()):
        sc = blind_scene(entry["objects"])
        try:
            steps = ground(expand_swaps(parse(entry["instruction"]), sc), sc, random.Random(0))
        except GroundingError as exc:
            assert "no scene description" in str(exc), (task, exc)
            refused.append(task)
            continue
        assert steps and all(s.obj in sc.objects or s.obj in sc.regions for s in steps)
    assert len(refused) == 10  # 9 beside-placements and lh10's swap
