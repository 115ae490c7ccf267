import json

import pytest

from core.errors import CorruptStore, InvalidInput
from tools.evolution.rules import RuleStore, parse_rule

POLICIES = ["tamp", "bc_articulated"]


def test_a_valid_rule_is_stored_versioned_and_rollback_restores_the_exact_state(tmp_path):
    store = RuleStore(tmp_path / "rules.json")
    rule = parse_rule({"id": "camera_prefers_tamp", "description": "images unreliable under camera shift",
                       "when": {"skill": "pick_place_on", "perturbation": "camera"}, "prefer": "tamp"}, POLICIES)
    v1 = store.add(rule, "camera perturbation failures of bc_articulated")
    assert store.rules()[0]["prefer"] == "tamp"
    store.remove("camera_prefers_tamp", "test")
    assert store.rules() == []
    store.doc.rollback(v1, "undo removal")
    assert store.rules()[0]["id"] == "camera_prefers_tamp"
    reopened = RuleStore(tmp_path / "rules.json")
    assert reopened.rules() == store.rules() and reopened.doc.version == 3


@pytest.mark.parametrize("raw,field", [
    ({"id": "x", "description": "d", "prefer": "rm -rf /"}, "rule.prefer"),
    ({"id": "x", "description": "d", "prefer": "tamp", "code": "import os"}, "rule.code"),
    ({"id": "Bad Id", "description": "d", "prefer": "tamp"}, "rule.id"),
    ({"id": "x", "description": "d", "when": {"skill": "fly"}, "prefer": "tamp"}, "rule.when.skill"),
    ({"id": "x", "description": "d"}, "rule"),
    ({"id": "x", "description": "d", "prefer": "tamp", "weight": 99}, "rule.weight"),
])
def test_malformed_or_unsafe_rules_get_a_field_level_error(raw, field):
    with pytest.raises(InvalidInput) as exc:
        parse_rule(raw, POLICIES)
    assert exc.value.field == field


def test_a_foreign_file_is_refused_not_overwritten(tmp_path):
    p = tmp_path / "rules.json"
    p.write_text(json.dumps({"hello": "world"}))
    with pytest.raises(CorruptStore):
        RuleStore(p)
    assert json.loads(p.read_text()) == {"hello": "world"}
