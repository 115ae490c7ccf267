"""Every enumeration a tool returns, as its outputSchema states it: one snapshot of where the enums are
(tool -> field path -> values), and the same enums in the OpenAPI document of the HTTP API.

Regenerate after a deliberate change with
``ROBOHARNESS_UPDATE_SNAPSHOTS=1 .venv/bin/python -m pytest tests/tools/test_result_enums.py``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import anyio
import httpx

from server.http_app import create_app
from tests.server.helpers import build_test_mcp, fake_settings
from tools.catalog import build_registry

SNAPSHOT = Path(__file__).parent / "snapshots" / "result_enums.json"


def enums(node: dict[str, Any], defs: dict[str, Any], path: str = "") -> dict[str, list[Any]]:
    """field path -> allowed values, for every enum or const under ``node`` (lists entered, ``*`` = a
    map's values, ``[i]`` = a tuple's i-th item); ``defs`` resolves ``#/$defs/…`` or ``#/components/…``."""
    ref = node.get("$ref")
    if ref is not None:
        return enums(defs[ref.rsplit("/", 1)[-1]], defs, path)
    out: dict[str, list[Any]] = {}
    if "enum" in node or "const" in node:
        out.setdefault(path, []).extend(node.get("enum", [node.get("const")]))
    for key in ("anyOf", "oneOf"):
        for sub in node.get(key, []):
            for p, values in enums(sub, defs, path).items():
                out.setdefault(p, []).extend(values)
    for name, sub in node.get("properties", {}).items():
        out.update(enums(sub, defs, f"{path}.{name}" if path else name))
    if isinstance(node.get("additionalProperties"), dict):
        out.update(enums(node["additionalProperties"], defs, f"{path}.*"))
    if isinstance(node.get("items"), dict):
        out.update(enums(node["items"], defs, path))
    for i, sub in enumerate(node.get("prefixItems", [])):
        out.update(enums(sub, defs, f"{path}[{i}]"))
    return out


def _registry_enums() -> dict[str, dict[str, list[Any]]]:
    table = {}
    for t in build_registry():
        schema = t.output_schema()
        found = enums(schema, schema.get("$defs", {}))
        if found:
            table[t.name] = dict(sorted(found.items()))
    return dict(sorted(table.items()))


def test_the_enums_of_every_tool_result_match_their_snapshot():
    table = _registry_enums()
    text = json.dumps(table, indent=1) + "\n"
    if os.environ.get("ROBOHARNESS_UPDATE_SNAPSHOTS") == "1":
        SNAPSHOT.write_text(text)
    assert SNAPSHOT.read_text() == text, "a result enum changed; regenerate if deliberate"
    # the enumerations this issue typed: understanding verdicts, failure reasons, bridge and evolution
    for tool, field in (("check_input_quality", "verdict"), ("check_pose_uncertainty", "verdict"),
                        ("check_pose_uncertainty", "objects.verdict"),
                        ("check_visual_context", "per_policy.verdict"),
                        ("check_semantic_context", "per_policy.verdict"), ("score_state", "verdict"),
                        ("check_state_compatibility", "per_policy.verdict"), ("run_policy", "failure_reason"),
                        ("adapt_policy", "change.status"), ("list_evolution_changes", "changes.mechanism"),
                        ("report_persistent_failure", "suggestions.mechanism"),
                        ("get_policy_card", "type"), ("list_policies", "policies.type"),
                        ("describe_scene", "articulated.*")):
        assert field in table.get(tool, {}), (tool, field)


def test_the_http_api_documents_the_same_enums_as_mcp(tmp_path):
    app = create_app(build_test_mcp(tmp_path), fake_settings(tmp_path))

    async def spec() -> dict[str, Any]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://127.0.0.1") as c:
            return (await c.get("/openapi.json")).json()

    doc = anyio.run(spec)
    components = doc["components"]["schemas"]
    for tool, expected in _registry_enums().items():
        ok = doc["paths"][f"/tools/{tool}"]["post"]["responses"]["200"]
        schema = ok["content"]["application/json"]["schema"]
        assert dict(sorted(enums(schema, components).items())) == expected, tool
