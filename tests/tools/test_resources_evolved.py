"""A card revised by metadata evolution is what the card resource serves."""

from core.paths import POLICY_CARDS_DIR
from tools.resources import ResourceStore


def test_the_card_resource_serves_the_evolved_card(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path))
    store = ResourceStore(tmp_path / "resources")
    shipped, _ = store.read("roboharness://cards/tamp")
    assert shipped == (POLICY_CARDS_DIR / "tamp.md").read_text()
    (tmp_path / "cards").mkdir()
    (tmp_path / "cards" / "tamp.md").write_text(shipped.replace("version: ", "version: 9", 1))
    evolved, mime = store.read("roboharness://cards/tamp")
    assert mime == "text/markdown" and evolved != shipped and "tamp" in store.cards()
