"""Snapshots of the schemas agents see for the bridge and understanding tools.

Regenerate after a deliberate change with
``ROBOHARNESS_UPDATE_SNAPSHOTS=1 .venv/bin/python -m pytest tests/tools/understanding/test_schemas.py``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tools.catalog import TOOL_MODULES, build_registry

SNAPSHOTS = Path(__file__).parent / "snapshots"
MODULES = ("tools.bridge_tools", "tools.understanding.tools")


def test_modules_are_in_the_catalog() -> None:
    assert set(MODULES) <= set(TOOL_MODULES)


@pytest.mark.parametrize("module", MODULES)
def test_schemas_match_their_snapshots(module: str) -> None:
    update = os.environ.get("ROBOHARNESS_UPDATE_SNAPSHOTS") == "1"
    SNAPSHOTS.mkdir(exist_ok=True)
    for t in build_registry((module,)):
        snap = {"name": t.name, "group": t.group, "description": t.description, "annotations": t.annotations(),
                "long_running": t.long_running, "input_schema": t.input_schema(), "output_schema": t.output_schema()}
        text = json.dumps(snap, indent=2, sort_keys=True) + "\n"
        path = SNAPSHOTS / f"{t.name}.json"
        if update:
            path.write_text(text)
            continue
        assert path.exists(), f"no snapshot for {t.name}: run with ROBOHARNESS_UPDATE_SNAPSHOTS=1"
        assert path.read_text() == text, f"the schema of {t.name} changed; regenerate if deliberate"
        for name, prop in t.input_schema().get("properties", {}).items():
            assert prop.get("description"), f"{t.name}.{name} has no description for the agent"
