"""The tool registry: explicit registration, helpful failures, and the schemas agents see (snapshots).

Regenerate the snapshots after a deliberate schema change with
``ROBOHARNESS_UPDATE_SNAPSHOTS=1 .venv/bin/python -m pytest tests/tools/test_registry.py``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from pydantic import BaseModel, Field

from core.errors import InvalidInput, UnknownTool
from tools.catalog import TOOL_MODULES, build_registry
from tools.registry import ToolRegistry, tool

SNAPSHOTS = Path(__file__).parent / "snapshots"
SNAPSHOT_MODULES = ("tools.session_tools", "tools.policy_tools", "tools.card_tools", "tools.evolution.tools",
                    "tools.memory_tools", "tools.safety_tools")


class EchoInput(BaseModel):
    text: str = Field(min_length=1, description="text to echo")
    times: int = Field(default=1, ge=1, le=5, description="repetitions")


class EchoResult(BaseModel):
    text: str = Field(description="the echoed text")


def _echo(name: str = "echo"):
    @tool(name, "session", EchoInput, EchoResult, read_only=True)
    def echo(inp: EchoInput, ctx) -> EchoResult:
        """Echo the text back."""
        return EchoResult(text=inp.text * inp.times)

    return echo


def test_duplicate_names_are_rejected_at_start_up():
    reg = ToolRegistry([_echo()])
    with pytest.raises(ValueError, match="duplicate tool name 'echo'"):
        reg.add(_echo())


def test_unknown_tool_suggests_the_closest_names():
    reg = ToolRegistry([_echo("start_session"), _echo("end_session")])
    with pytest.raises(UnknownTool) as err:
        reg.get("start_sesion")
    assert err.value.suggestions[0] == "start_session"
    assert "end_session" in str(err.value)


def test_validation_names_the_bad_field():
    reg = ToolRegistry([_echo()])
    with pytest.raises(InvalidInput) as err:
        reg.validate("echo", {"text": "hi", "times": 9})
    assert err.value.field == "times"
    with pytest.raises(InvalidInput) as err:
        reg.validate("echo", {})
    assert err.value.field == "text"
    assert reg.validate("echo", {"text": "a"}).times == 1


def test_tools_need_a_docstring_and_a_known_group():
    with pytest.raises(ValueError, match="docstring"):
        tool("x", "session", EchoInput, EchoResult)(lambda inp, ctx: EchoResult(text=""))
    with pytest.raises(ValueError, match="unknown group"):
        @tool("y", "gardening", EchoInput, EchoResult)
        def y(inp, ctx):
            """Doc."""


def _fields_without_description(schema: dict, where: str = "") -> list[str]:
    missing = []
    for name, prop in schema.get("properties", {}).items():
        if "description" not in prop:
            missing.append(f"{where}{name}")
    for def_name, sub in schema.get("$defs", {}).items():
        missing += _fields_without_description(sub, f"{def_name}.")
    return missing


def test_every_catalog_tool_is_described_for_the_agent():
    reg = build_registry()
    assert len(reg) >= 7 and "tools.session_tools" in TOOL_MODULES
    for t in reg:
        assert len(t.description) > 30, t.name
        for schema in (t.input_schema(), t.output_schema()):
            assert schema["type"] == "object"
            assert _fields_without_description(schema) == [], t.name


def _snapshot(t) -> dict:
    return {"name": t.name, "group": t.group, "description": t.description, "annotations": t.annotations(),
            "long_running": t.long_running, "input_schema": t.input_schema(), "output_schema": t.output_schema()}


@pytest.mark.parametrize("module", SNAPSHOT_MODULES)
def test_schemas_match_their_snapshots(module):
    reg = build_registry((module,), evaluation=True)  # the evaluator's tools have schemas too
    update = os.environ.get("ROBOHARNESS_UPDATE_SNAPSHOTS") == "1"
    SNAPSHOTS.mkdir(exist_ok=True)
    for t in reg:
        path = SNAPSHOTS / f"{t.name}.json"
        current = json.dumps(_snapshot(t), indent=2, sort_keys=True) + "\n"
        if update:
            path.write_text(current)
            continue
        assert path.exists(), f"no snapshot for {t.name}: run with ROBOHARNESS_UPDATE_SNAPSHOTS=1"
        assert path.read_text() == current, (f"the schema of {t.name} changed; if deliberate, regenerate with "
                                             "ROBOHARNESS_UPDATE_SNAPSHOTS=1")
