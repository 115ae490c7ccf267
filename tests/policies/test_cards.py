"""Policy-card model: validation at load with errors naming the field and the file, and versioned,
reversible updates."""

from __future__ import annotations

from pathlib import Path

import pytest

from core.errors import InvalidInput, UnknownPolicy
from policies.cards import CardRepository, load_card, parse_card

GOOD = """---
name: demo
type: learned
version: 1
summary: A demonstration card.
capabilities:
  skills: [open]
interface:
  observation_keys: [robot_state]
  action_space: OSC_POSE delta, 7-d
  action_units: 0.05 m / 0.5 rad per unit
  control_hz: 20
  action_chunking: {enabled: false}
historical_statistics:
  status: not_yet_measured
---
# Demo

Body text.
"""


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / f"{name}.md"
    path.write_text(text)
    return path


def test_a_good_card_loads_with_its_body(tmp_path: Path) -> None:
    card = load_card(write(tmp_path, "demo", GOOD))
    assert card.name == "demo" and card.type == "learned" and card.version == 1
    assert card.body.startswith("# Demo")
    assert card.interface.action_chunking.chunk_size == 1


@pytest.mark.parametrize("old,new,field", [
    ("control_hz: 20", "control_hz: -1", "interface.control_hz"),
    ("type: learned", "type: magic", "type"),
    ("version: 1", "version: zero", "version"),
    ("  skills: [open]", "  objects: [bowl]", "capabilities.skills"),
    ("summary: A demonstration card.\n", "summary: A demonstration card.\ncolour: red\n", "colour"),
])
def test_a_bad_card_names_the_field_and_the_file(tmp_path: Path, old: str, new: str, field: str) -> None:
    path = write(tmp_path, "demo", GOOD.replace(old, new))
    with pytest.raises(InvalidInput) as err:
        load_card(path)
    assert err.value.field == field
    assert str(path) in err.value.message
    assert err.value.details["file"] == str(path)


def test_a_remote_card_needs_an_endpoint(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="endpoint"):
        load_card(write(tmp_path, "demo", GOOD.replace("type: learned", "type: remote")))


def test_an_endpoint_must_be_a_websocket_url(tmp_path: Path) -> None:
    text = GOOD.replace("type: learned", "type: remote").replace(
        "historical_statistics:", "endpoint: {url: 'http://x:8000'}\nhistorical_statistics:")
    with pytest.raises(InvalidInput) as err:
        load_card(write(tmp_path, "demo", text))
    assert err.value.field == "endpoint.url"


def test_missing_front_matter_and_bad_yaml_are_clear(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="front matter"):
        parse_card("# just markdown\n", "x.md")
    with pytest.raises(InvalidInput, match="not valid YAML"):
        parse_card("---\nname: [unclosed\n---\n", "x.md")


def test_the_name_must_match_the_file(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput) as err:
        load_card(write(tmp_path, "other", GOOD))
    assert err.value.field == "name"


def test_statistics_must_be_consistent(tmp_path: Path) -> None:
    text = GOOD.replace("  status: not_yet_measured", "  status: measured\n  per_skill:\n"
                        "    open: {attempts: 3, successes: 5}")
    with pytest.raises(InvalidInput) as err:
        load_card(write(tmp_path, "demo", text))
    assert err.value.field.startswith("historical_statistics.per_skill.open")


def test_unknown_policy_suggests_the_closest(tmp_path: Path) -> None:
    write(tmp_path, "demo", GOOD)
    with pytest.raises(UnknownPolicy) as err:
        CardRepository(tmp_path, tmp_path / "h").get("dmeo")
    assert err.value.suggestions == ["demo"]


def test_save_bumps_the_version_and_revert_restores_it(tmp_path: Path) -> None:
    write(tmp_path, "demo", GOOD)
    repo = CardRepository(tmp_path, tmp_path / "history")
    card = repo.get("demo")
    changed = repo.save(card.model_copy(update={"summary": "Better summary."}), reason="clearer wording")
    assert changed.version == 2 and repo.get("demo").summary == "Better summary."
    assert repo.history("demo") == [{"version": 1, "superseded_by": 2, "reason": "clearer wording",
                                     "at": repo.history("demo")[0]["at"]}]
    back = repo.revert("demo", 1)
    assert back.version == 3 and repo.get("demo").summary == "A demonstration card."
    assert [h["version"] for h in repo.history("demo")] == [1, 2]
    with pytest.raises(InvalidInput):
        repo.revert("demo", 9)


def test_save_refuses_an_invalid_edit_and_keeps_the_file(tmp_path: Path) -> None:
    path = write(tmp_path, "demo", GOOD)
    repo = CardRepository(tmp_path, tmp_path / "history")
    card = repo.get("demo")
    bad = card.model_copy(update={"version": 0})
    bad.interface.__dict__["control_hz"] = -3.0  # model_copy skips validation; save must not
    with pytest.raises(InvalidInput) as err:
        repo.save(bad, reason="broken")
    assert err.value.field == "interface.control_hz"
    assert path.read_text() == GOOD


def test_a_card_round_trips_through_markdown(tmp_path: Path) -> None:
    card = load_card(write(tmp_path, "demo", GOOD))
    assert parse_card(card.to_markdown(), "rt.md") == card


def test_an_evolved_card_is_set_aside_when_the_shipped_card_changes(tmp_path: Path) -> None:
    shipped, evolved = tmp_path / "shipped", tmp_path / "evolved"
    shipped.mkdir()
    write(shipped, "demo", GOOD)
    repo = CardRepository(shipped, tmp_path / "history", evolved_dir=evolved)
    revised = repo.save(repo.get("demo").model_copy(update={"summary": "Revised from outcomes."}), reason="evidence")
    assert repo.get("demo").summary == "Revised from outcomes." and revised.version == 2
    # a new release of the policy ships a new card: the old revision describes another policy
    write(shipped, "demo", GOOD.replace("A demonstration card.", "Retrained release."))
    assert repo.get("demo").summary == "Retrained release."
    assert (evolved / "demo.md").is_file()  # set aside, not deleted
    again = repo.save(repo.get("demo").model_copy(update={"summary": "Revised again."}), reason="new evidence")
    assert again.version == 3 and repo.get("demo").summary == "Revised again."  # no version number reused


def test_an_evolved_card_without_a_recorded_base_is_not_trusted(tmp_path: Path) -> None:
    shipped, evolved = tmp_path / "shipped", tmp_path / "evolved"
    shipped.mkdir()
    evolved.mkdir()
    write(shipped, "demo", GOOD)
    write(
        evolved, "demo", GOOD.replace("A demonstration card.", "Legacy revision.").replace("version: 1", "version: 7")
    )
    repo = CardRepository(shipped, tmp_path / "history", evolved_dir=evolved)
    assert repo.get("demo").summary == "A demonstration card."
    write(evolved, "only_here", GOOD.replace("name: demo", "name: only_here"))
    assert repo.get("only_here").name == "only_here"  # nothing shipped to be out of date with


def test_every_shipped_card_validates() -> None:
    """A card edit that breaks its YAML (an unquoted ': ' in a constraint) fails here, not in an episode."""
    from core.paths import POLICY_CARDS_DIR

    names = sorted(p.stem for p in POLICY_CARDS_DIR.glob("*.md"))
    assert {"tamp", "bc_articulated", "bc_pickplace"} <= set(names)
    for name in names:
        card = load_card(POLICY_CARDS_DIR / f"{name}.md")
        assert card.name == name and all(isinstance(c, str) for c in card.front_matter()["constraints"])
