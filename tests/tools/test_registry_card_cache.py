"""get_policy_card through the registry serves cached cards, yet sees every change at once: an edit
of the file, an evolved card appearing in the data home (it wins over the shipped one) and a save."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import pytest

import policies.cards as cards_module
from core.errors import UnknownPolicy
from core.paths import POLICY_CARDS_DIR
from policies.cards import CardRepository
from tools.card_tools import TOOLS
from tools.context import ToolContext
from tools.registry import ToolRegistry


def with_version(text: str, version: int) -> str:
    return re.sub(r"^version: \d+$", f"version: {version}", text, count=1, flags=re.M)


@pytest.fixture()
def setup(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    (shipped / "tamp.md").write_text((POLICY_CARDS_DIR / "tamp.md").read_text(encoding="utf-8"), encoding="utf-8")
    repo = CardRepository(shipped, history_dir=tmp_path / "history", evolved_dir=tmp_path / "evolved")
    loads: list[Path] = []
    real = cards_module.load_card

    def counting(path: Path | str):
        loads.append(Path(path))
        return real(path)

    monkeypatch.setattr(cards_module, "load_card", counting)
    registry = ToolRegistry(TOOLS)
    ctx = ToolContext({"cards": lambda: repo})

    def call(name: str = "tamp"):
        t = registry.get("get_policy_card")
        return t.handler(registry.validate("get_policy_card", {"name": name}), ctx)

    return shipped, tmp_path / "evolved", repo, loads, call


def test_a_repeated_read_does_not_parse_the_card_again(setup) -> None:
    _, _, _, loads, call = setup
    first, second = call(), call()
    assert first == second and len(loads) == 1


def test_an_edited_card_file_is_seen_on_the_next_call(setup) -> None:
    shipped, _, _, loads, call = setup
    assert call().version != 70
    text = (shipped / "tamp.md").read_text(encoding="utf-8")
    (shipped / "tamp.md").write_text(with_version(text, 70), encoding="utf-8")
    assert call().version == 70 and len(loads) == 2


def test_an_evolved_card_wins_over_the_cached_shipped_one(setup) -> None:
    shipped, evolved, _, _, call = setup
    shipped_version = call().version
    evolved.mkdir()
    text = (shipped / "tamp.md").read_text(encoding="utf-8")
    (evolved / "tamp.md").write_text(with_version(text, 40), encoding="utf-8")
    # an evolved card names the shipped release it revises (policies/cards.py); it wins only over that one
    (evolved / "tamp.base").write_text(hashlib.sha256((shipped / "tamp.md").read_bytes()).hexdigest())
    assert call().version == 40
    (evolved / "tamp.md").unlink()  # a rollback that removes the evolved file: the shipped card again
    assert call().version == shipped_version


def test_a_saved_card_is_served_at_its_new_version(setup) -> None:
    _, _, repo, _, call = setup
    before = call()
    card = repo.get("tamp")
    repo.save(card.model_copy(update={"summary": "revised summary"}), reason="test")
    after = call()
    assert after.version == before.version + 1 and after.front_matter["summary"] == "revised summary"


def test_an_unknown_or_deleted_card_is_an_unknown_policy(setup) -> None:
    shipped, _, _, _, call = setup
    call()
    (shipped / "tamp.md").unlink()
    with pytest.raises(UnknownPolicy):
        call()
    with pytest.raises(UnknownPolicy):
        call("no_such_policy")
