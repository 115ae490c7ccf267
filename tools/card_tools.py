"""Policy-card tools: which policies exist and what each card says (capabilities, interface, limits).

An agent reads these before routing a subtask: ``list_policies`` for the overview (name, type,
summary, skills), ``get_policy_card`` for one card's full front matter and Markdown body. The card
is also a resource (``roboharness://cards/{name}``), so MCP clients can read or attach it directly.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from policies.cards import CardRepository, PolicyCard, PolicyType
from tools.context import ToolContext
from tools.registry import Tool, tool

CARD_URI = "roboharness://cards/{name}"


def _cards(ctx: ToolContext) -> CardRepository:
    try:
        return ctx.service("cards")  # type: ignore[no-any-return]
    except KeyError:  # a context without the composition root's services (tests, scripts)
        return CardRepository()


class ListPoliciesInput(BaseModel):
    type: str | None = Field(default=None, max_length=32,
                             description="only cards of this type: tamp, learned, remote, scripted")
    skill: str | None = Field(default=None, max_length=64,
                              description="only policies whose card lists this skill, e.g. 'open'")


class PolicySummary(BaseModel):
    name: str = Field(description="policy name; pass it as `policy` to run_policy and `name` to get_policy_card")
    type: PolicyType = Field(description="what kind of policy it is: a planner (tamp), learned, remote or scripted")
    version: int = Field(description="card version (bumped on every change)")
    summary: str = Field(description="what the policy is, in one or two sentences")
    skills: list[str] = Field(description="skills the card claims (check the historical statistics too)")
    measured: bool = Field(description="whether the card has measured success statistics yet")
    card_uri: str = Field(description="resource URI of the full card")


class ListPoliciesResult(BaseModel):
    policies: list[PolicySummary] = Field(description="one entry per policy card")


@tool("list_policies", "policies", ListPoliciesInput, ListPoliciesResult, read_only=True, idempotent=True)
def list_policies(inp: ListPoliciesInput, ctx: ToolContext) -> ListPoliciesResult:
    """List the robot policies available (TAMP planner, learned policies, remote policies) with their
    type, summary and claimed skills. Read a policy's full card with get_policy_card before relying
    on it: the card's constraints and historical statistics say where it fails."""
    out = []
    for card in _cards(ctx).all():
        if inp.type and card.type != inp.type:
            continue
        if inp.skill and inp.skill not in card.capabilities.skills:
            continue
        out.append(PolicySummary(name=card.name, type=card.type, version=card.version, summary=card.summary,
                                 skills=list(card.capabilities.skills),
                                 measured=card.historical_statistics.status == "measured",
                                 card_uri=CARD_URI.format(name=card.name)))
    return ListPoliciesResult(policies=out)


class GetPolicyCardInput(BaseModel):
    name: str = Field(min_length=1, max_length=128, description="policy name from list_policies")


class GetPolicyCardResult(BaseModel):
    name: str = Field(description="policy name")
    version: int = Field(description="card version")
    type: PolicyType = Field(description="what kind of policy it is (front_matter.type)")
    # Untyped on purpose: an MCP client validates every result against its outputSchema, and the SDK's
    # jsonschema took 13-21 ms per call on the full card's schema (0.3 ms on this one).
    front_matter: dict[str, Any] = Field(
        description="the card's machine-readable metadata: type, capabilities, interface, constraints, "
                    "assumptions, training_tasks, historical_statistics, endpoint")
    body: str = Field(description="the card's Markdown body: what it is, when to use it, failure modes")
    card_uri: str = Field(description="resource URI of the card (text/markdown)")


def _card_result(card: PolicyCard) -> GetPolicyCardResult:
    return GetPolicyCardResult(name=card.name, version=card.version, type=card.type,
                               front_matter=card.front_matter(), body=card.body,
                               card_uri=CARD_URI.format(name=card.name))


# card name -> (the cached card, its answer). The fast path hands the *same* result instance back while
# the repository hands back the same card object (it does so while the file is unchanged), so a
# transport can keep that answer's encoding (server/mcp_app.py); a changed card is a new object, hence
# a new answer. Only the transports' fast path uses it: they serialize the answer and never change it.
_answers: dict[str, tuple[PolicyCard, GetPolicyCardResult]] = {}


def _cached_card(inp: GetPolicyCardInput, ctx: ToolContext) -> GetPolicyCardResult | None:
    """The fast path: a card already parsed and unchanged on disk (one stat per folder), else None."""
    if "cards" not in ctx._instances:  # noqa: SLF001 - opening the service (imports) is the slow path's job
        return None
    card = _cards(ctx).cached(inp.name)
    if card is None:
        return None
    hit = _answers.get(card.name)
    if hit is not None and hit[0] is card:
        return hit[1]
    answer = _card_result(card)
    _answers[card.name] = (card, answer)
    return answer


@tool("get_policy_card", "policies", GetPolicyCardInput, GetPolicyCardResult, read_only=True, idempotent=True,
      fast=_cached_card)
def get_policy_card(inp: GetPolicyCardInput, ctx: ToolContext) -> GetPolicyCardResult:
    """Read one policy card: capabilities (skills, objects, scenes), interface (observation keys,
    action space and units, control frequency, action chunking), constraints, assumptions, training
    tasks and historical statistics, plus the Markdown notes. An unknown name lists the policies."""
    return _card_result(_cards(ctx).get(inp.name))


TOOLS: list[Tool] = [list_policies, get_policy_card]
