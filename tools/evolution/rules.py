"""Harness refinement as data: declarative routing and invocation rules, validated, never code.

A rule says "when <conditions> prefer/avoid <policy>" (weight added to/subtracted from the routing
score) or "when <conditions> require a bridge". Conditions and names are closed vocabularies:
anything else is refused with a field-level error, so no tool ever executes what it was sent.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from core.errors import InvalidInput
from core.paths import data_home
from core.versioned import VersionedDoc
from sim.subtasks import SKILLS
from sim.types import PERTURBATION_CATEGORIES

_IDENT = re.compile(r"^[a-z][a-z0-9_]{0,63}$")


class RuleCondition(BaseModel):
    model_config = ConfigDict(extra="forbid")
    skill: str | None = Field(default=None, description="subtask skill the rule applies to (pick_place_on, open, …)")
    object: str | None = Field(default=None, description="object category (e.g. akita_black_bowl)")
    perturbation: str | None = Field(default=None, description="perturbation category in force (camera, lighting, …)")
    input_quality_ok: bool | None = Field(default=None, description="only when the image-quality check passed/failed")

    @field_validator("skill")
    @classmethod
    def _skill(cls, v: str | None) -> str | None:
        if v is not None and v not in SKILLS:
            raise ValueError(f"unknown skill {v!r}; one of {', '.join(SKILLS)}")
        return v

    @field_validator("perturbation")
    @classmethod
    def _pert(cls, v: str | None) -> str | None:
        if v is not None and v not in PERTURBATION_CATEGORIES:
            raise ValueError(f"unknown perturbation {v!r}; one of {', '.join(PERTURBATION_CATEGORIES)}")
        return v

    @field_validator("object")
    @classmethod
    def _obj(cls, v: str | None) -> str | None:
        if v is not None and not _IDENT.match(v):
            raise ValueError("an object category is lower-case letters, digits and '_'")
        return v


class RoutingRule(BaseModel):
    model_config = ConfigDict(extra="forbid")
    id: str = Field(description="rule identifier: lower-case letters, digits, '_'")
    description: str = Field(max_length=300, description="why the rule exists, for people and agents")
    when: RuleCondition = Field(default_factory=RuleCondition, description="conditions, all must hold")
    prefer: str | None = Field(default=None, description="policy to prefer when the conditions hold")
    avoid: str | None = Field(default=None, description="policy to avoid when the conditions hold")
    action: Literal["route", "require_bridge"] = Field("route", description="route: prefer/avoid a policy; "
                                                      "require_bridge: always bridge at this handoff")
    weight: float = Field(1.0, ge=0.0, le=3.0, description="routing-score bonus/penalty")

    @field_validator("id")
    @classmethod
    def _id(cls, v: str) -> str:
        if not _IDENT.match(v):
            raise ValueError("rule id must be lower-case letters, digits and '_' (max 64)")
        return v

    @model_validator(mode="after")
    def _target(self) -> RoutingRule:
        if self.action == "route" and not (self.prefer or self.avoid):
            raise ValueError("a route rule needs 'prefer' or 'avoid'")
        return self


def parse_rule(raw: dict[str, Any], known_policies: list[str]) -> RoutingRule:
    try:
        rule = RoutingRule.model_validate(raw)
    except ValidationError as exc:
        e = exc.errors(include_url=False)[0]
        path = ".".join(str(p) for p in e["loc"])
        field = f"rule.{path}" if path else "rule"
        raise InvalidInput(f"invalid {field!r}: {e['msg']}", field=field) from None
    for fld in ("prefer", "avoid"):
        name = getattr(rule, fld)
        if name is not None and name not in known_policies:
            raise InvalidInput(f"rule.{fld}: unknown policy {name!r}; one of {', '.join(known_policies)}",
                               field=f"rule.{fld}")
    return rule


class RuleStore:
    def __init__(self, path: Path | None = None):
        self.doc = VersionedDoc(path or data_home() / "routing_rules.json", "routing-rules", {"rules": []})

    def rules(self) -> list[dict[str, Any]]:
        return list(self.doc.state["rules"])

    def add(self, rule: RoutingRule, reason: str, evidence: dict[str, Any] | None = None) -> int:
        return self.doc.update(lambda state: with_rule(state, rule), reason, evidence)

    def remove(self, rule_id: str, reason: str) -> int:
        rules = self.rules()
        if not any(r["id"] == rule_id for r in rules):
            raise InvalidInput(f"no rule {rule_id!r}; rules: {', '.join(r['id'] for r in rules) or 'none'}",
                               field="rule_id")
        return self.doc.update(lambda state: {**state, "rules": [r for r in state["rules"] if r["id"] != rule_id]},
                               reason)


def with_rule(state: dict[str, Any], rule: RoutingRule) -> dict[str, Any]:
    """The rules document with ``rule`` added (replacing a rule of the same id)."""
    return {**state, "rules": [r for r in state.get("rules", []) if r["id"] != rule.id] + [rule.model_dump()]}
