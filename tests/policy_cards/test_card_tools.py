"""list_policies / get_policy_card through the tool registry (validation included)."""

from __future__ import annotations

import pytest

from core.errors import InvalidInput, UnknownPolicy
from tools.card_tools import TOOLS
from tools.context import ToolContext
from tools.registry import ToolRegistry


@pytest.fixture()
def registry() -> ToolRegistry:
    return ToolRegistry(TOOLS)


def call(registry: ToolRegistry, name: str, args: dict) -> dict:
    t = registry.get(name)
    return t.handler(registry.validate(name, args), ToolContext()).model_dump()


def test_list_policies_gives_name_type_summary_skills(registry: ToolRegistry) -> None:
    out = call(registry, "list_policies", {})
    by_name = {p["name"]: p for p in out["policies"]}
    assert {"tamp", "pi05_libero", "bc_articulated", "bc_pickplace"} <= set(by_name)
    assert by_name["tamp"]["type"] == "tamp" and "pick_place_on" in by_name["tamp"]["skills"]
    assert by_name["tamp"]["card_uri"] == "roboharness://cards/tamp"


def test_list_policies_filters_by_skill_and_type(registry: ToolRegistry) -> None:
    names = {p["name"] for p in call(registry, "list_policies", {"skill": "open"})["policies"]}
    assert "tamp" not in names and "bc_articulated" in names
    remote = call(registry, "list_policies", {"type": "remote"})["policies"]
    assert [p["name"] for p in remote] == ["pi05_libero"]


def test_get_policy_card_returns_front_matter_and_body(registry: ToolRegistry) -> None:
    out = call(registry, "get_policy_card", {"name": "tamp"})
    fm = out["front_matter"]
    assert fm["interface"]["control_hz"] == 20
    assert any("articulated" in c for c in fm["constraints"])
    assert out["body"].lstrip().startswith("# TAMP")


def test_get_policy_card_unknown_name_suggests(registry: ToolRegistry) -> None:
    with pytest.raises(UnknownPolicy) as err:
        call(registry, "get_policy_card", {"name": "tmap"})
    assert "tamp" in err.value.suggestions


def test_get_policy_card_validates_its_input(registry: ToolRegistry) -> None:
    with pytest.raises(InvalidInput) as err:
        call(registry, "get_policy_card", {"name": ""})
    assert err.value.field == "name"


def test_card_tools_are_read_only(registry: ToolRegistry) -> None:
    for t in registry:
        assert t.read_only and t.idempotent and t.group == "policies"
