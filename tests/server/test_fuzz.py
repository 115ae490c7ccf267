"""Fuzzing in the default suite: schemathesis against the running HTTP app (every operation, bounded by
examples and seconds; the only suite is the kinematic fake one, so no request can build a LIBERO scene),
and hypothesis properties of every tool's input model. The >= 50,000-request run is `roboharness bench
fuzz` (lab/bench/fuzz.py), outside the suite; this one keeps the property from regressing."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.errors import InvalidInput
from lab.bench.fuzz import CHECKS
from server.http_app import create_app
from tests.server.helpers import fake_only_mcp, fake_settings, live_uvicorn
from tools.catalog import build_registry
from tools.registry import MAX_ARGUMENT_BYTES

REGISTRY = build_registry()


@pytest.fixture(scope="module")
def url(tmp_path_factory) -> Iterator[str]:
    tmp = tmp_path_factory.mktemp("fuzz")
    mcp = fake_only_mcp(tmp, max_sessions=2, busy_wait_s=0.5)
    with live_uvicorn(create_app(mcp, fake_settings(tmp, busy_wait_s=0.5))) as base:
        yield base


def test_schemathesis_finds_no_server_error_and_no_answer_outside_the_documented_envelope(url, tmp_path):
    """Every check but positive_data_acceptance: the server refuses some schema-valid requests on purpose
    (a session that does not exist, pick-and-place without a target), as 404/409/422 in the envelope."""
    exe = Path(sys.executable).parent / "schemathesis"
    proc = subprocess.run(
        [str(exe), "run", f"{url}/openapi.json", "--checks", CHECKS, "--max-examples", "4", "--max-time", "45",
         "--seed", "1", "--workers", "1", "--request-timeout", "60", "--no-color"],
        capture_output=True, text=True, timeout=400, cwd=tmp_path,
        env={**os.environ, "SCHEMATHESIS_HOOKS": ""})
    summary = proc.stdout[proc.stdout.find("SUMMARY"):] if "SUMMARY" in proc.stdout else proc.stdout[-4000:]
    # schemathesis prints each failure (its check, the response, a curl command that reproduces it) before
    # the summary: keep it, so a failure in CI can be replayed
    failures = proc.stdout[:proc.stdout.find("SUMMARY")][-12000:] if "SUMMARY" in proc.stdout else ""
    assert proc.returncode == 0, failures + summary + proc.stderr[-2000:]
    assert "passed" in summary and "failures" not in summary.lower().split("test cases")[-1]


JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=12), inner, max_size=4),
    max_leaves=20,
)


def _arguments(tool_name: str) -> st.SearchStrategy[Any]:
    """Objects whose keys are mostly the tool's own fields, with any JSON values (and a few strangers)."""
    props = list(REGISTRY.get(tool_name).input_schema().get("properties", {}))
    keys = st.sampled_from(props) if props else st.text(max_size=8)
    return st.dictionaries(keys | st.text(max_size=8), JSON, max_size=6) | JSON


@pytest.mark.parametrize("tool_name", REGISTRY.names())
def test_any_json_is_the_input_model_or_an_invalid_input_naming_a_field(tool_name):
    t = REGISTRY.get(tool_name)
    fields = set(t.input_schema().get("properties", {}))

    @settings(max_examples=60, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(_arguments(tool_name))
    def check(arguments: Any) -> None:
        try:
            model = t.validate(arguments)
        except InvalidInput as exc:  # never anything else: no crash, no other error class
            assert exc.field == "(root)" or exc.field.split(".")[0] in fields, exc.field
            assert all(e["field"] == "(root)" or e["field"].split(".")[0] in fields for e in exc.details["errors"])
            return
        assert isinstance(model, t.input_model)
        again = t.validate(model.model_dump(mode="json"))  # what it accepted, it accepts as it dumps it
        assert again == model

    check()


def test_arguments_beyond_the_cap_are_refused_before_validation():
    t = REGISTRY.get("check_semantic_context")
    with pytest.raises(InvalidInput) as exc:
        t.validate({"instruction": "x" * (MAX_ARGUMENT_BYTES + 1)})
    assert exc.value.field == "(root)" and exc.value.details["max_bytes"] == MAX_ARGUMENT_BYTES


def test_every_input_number_text_and_list_is_bounded_in_the_schema():
    """A number without bounds reached SQLite as 2**70 (a 500); a text without one could be megabytes."""
    loose: list[str] = []

    def walk(node: Any, path: str, defs: dict[str, Any]) -> None:
        if isinstance(node, dict) and "$ref" in node:
            node = defs[node["$ref"].split("/")[-1]]
        if not isinstance(node, dict):
            return
        for alt in node.get("anyOf", []):
            walk(alt, path, defs)
        kind = node.get("type")
        low = "minimum" in node or "exclusiveMinimum" in node
        high = "maximum" in node or "exclusiveMaximum" in node
        if kind == "integer" and not (low and high):
            loose.append(f"{path}: integer")
        if kind == "number" and not high:
            loose.append(f"{path}: number")
        if kind == "string" and "maxLength" not in node and "enum" not in node and "const" not in node:
            loose.append(f"{path}: string")
        if kind == "array" and "maxItems" not in node:
            loose.append(f"{path}: array")
        items = node.get("items", {})
        if kind == "array" and items.get("type") != "string":  # the texts of a list: the argument cap bounds them
            walk(items, path + "[]", defs)
        for name, prop in node.get("properties", {}).items():
            walk(prop, f"{path}.{name}", defs)

    for t in REGISTRY:
        schema = t.input_schema()
        walk(schema, t.name, schema.get("$defs", {}))
    assert loose == []
