"""Every card shipped in policy_cards/ validates, and says what its policy really is."""

from __future__ import annotations

import pytest

from core.paths import POLICY_CARDS_DIR
from policies.cards import CardRepository, load_card
from sim.subtasks import SKILLS

SHIPPED = ("tamp", "pi05_libero", "bc_articulated", "bc_pickplace", "bc_libero")


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_card_validates(name: str) -> None:
    card = load_card(POLICY_CARDS_DIR / f"{name}.md")
    assert card.name == name
    assert card.version >= 1
    assert set(card.capabilities.skills) <= set(SKILLS)
    assert card.body.strip()


def test_every_card_in_the_folder_validates() -> None:
    names = CardRepository(POLICY_CARDS_DIR).names()
    assert set(SHIPPED) <= set(names)
    for card in CardRepository(POLICY_CARDS_DIR).all():
        assert card.interface.control_hz > 0


def test_tamp_card_claims_pick_and_place_and_closing_only() -> None:
    card = load_card(POLICY_CARDS_DIR / "tamp.md")
    assert card.type == "tamp"
    assert set(card.capabilities.skills) == {"pick_place_on", "pick_place_in", "close"}
    parts = [o for o in card.capabilities.objects if " " in o]
    assert parts and all(o.endswith("(closing only)") for o in parts)  # a fixture's parts: for closing only


def test_tamp_card_objects_match_its_object_table() -> None:
    """Its object types are the table's; a fixture's entry names drawers the table lets it push shut (with a
    slide and a handle height), levels it was measured on."""
    from policies.tamp.knowledge import default_object_table

    table = default_object_table()
    card = load_card(POLICY_CARDS_DIR / "tamp.md")
    assert {o for o in card.capabilities.objects if " " not in o} == set(table.objects)
    for entry in (o for o in card.capabilities.objects if " " in o):
        fixture, _, rest = entry.partition(" ")
        regions = table.fixtures[fixture].regions
        for level in ("top", "middle", "bottom"):
            if level in rest.replace(",", " ").split():
                spec = regions[f"{level}_region"]
                assert spec.front_height is not None and spec.slide is not None, entry


def test_remote_card_has_an_endpoint_and_chunking() -> None:
    card = load_card(POLICY_CARDS_DIR / "pi05_libero.md")
    assert card.type == "remote"
    assert card.endpoint is not None and card.endpoint.url.startswith("ws://")
    assert card.interface.action_chunking.enabled


@pytest.mark.parametrize("name", ["bc_articulated", "bc_pickplace"])
def test_learned_cards_start_unmeasured(name: str) -> None:
    card = load_card(POLICY_CARDS_DIR / f"{name}.md")
    assert card.type == "learned"
    assert card.training_tasks
