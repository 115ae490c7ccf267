"""The lexicon is one data file covering every LIBERO object and fixture category, read without surprises."""

import pytest

from agent.lexicon import LEXICON_FILE, build, lexicon
from agent.parsing import parse


def test_every_category_of_libero_s_asset_list_has_an_entry():
    from sim.libero_setup import ensure_libero

    ensure_libero()
    from libero.libero.envs.objects import get_object_dict

    libero = set(get_object_dict()) - {"target_zone"}  # a zone, not a thing one names
    assert libero <= set(lexicon().categories), sorted(libero - set(lexicon().categories))


@pytest.mark.parametrize("category", sorted(lexicon().categories))
def test_each_category_is_named_by_its_nouns(category):
    cat = lexicon().categories[category]
    words = " ".join(sorted(cat.colours) + [cat.nouns[0]])
    (step,) = parse(f"put the {words} on the plate" if category != "plate" else "put the plate on the stove")
    assert category in step.obj.categories


def test_a_bare_yaml_boolean_is_refused_with_its_place():
    import yaml

    data = yaml.safe_load(LEXICON_FILE.read_text())
    data["prepositions"]["on"].append(True)  # what `[on, off]` unquoted would load as
    with pytest.raises(ValueError, match="prepositions/on"):
        build(data)


def test_parts_carry_what_holds_inside():
    shelf = lexicon().categories["wooden_two_layer_shelf"]
    assert shelf.part("top_region").holds_inside and shelf.part("top_region").default
    assert not shelf.part("top_side").holds_inside and shelf.under == "bottom_region"
    assert lexicon().categories["wooden_cabinet"].openable and lexicon().categories["flat_stove"].switch
