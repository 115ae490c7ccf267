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


def test_tamp_card_claims_only_pick_and_place() -> None:
    card = load_card(POLICY_CARDS_DIR / "tamp.md")
    assert card.type == "tamp"
    assert set(card.capabilities.skills) == {"pick_place_on", "pick_place_in"}


def test_tamp_card_objects_match_its_object_table() -> None:
    from policies.tamp.knowledge import default_object_table

    card = load_card(POLICY_CARDS_DIR / "tamp.md")
    assert set(card.capabilities.objects) == set(default_object_table().objects)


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
