"""The typed seam (agent/seam.py, agent/vocabulary.py) against the real server's tools/list: every value
the agent compares a result field with is in that field's enum, a value outside it is a clear error
when the session starts, and a result or error envelope that breaks its schema is reported as such by
the client, over a real MCP session."""

from __future__ import annotations

from typing import Any

import anyio
import pytest
from mcp import Client

from agent.client import HarnessClient, Trace
from agent.seam import ANY_TOOL, ResultSchemaError, Seam, SeamError, Term
from agent.vocabulary import TERMS
from core.errors import InvalidState
from server.mcp_app import RoboHarnessMCP, mcp_tool
from server.services import build_context
from tests.server.helpers import fake_settings
from tools.catalog import build_registry
from tools.registry import ToolRegistry, tool
from tools.understanding.tools import InputQualityInput, InputQualityResult


def _listing() -> list[Any]:
    """What tools/list gives an MCP client: the product's registry as the MCP adapter lists it."""
    return [mcp_tool(t) for t in build_registry()]


def test_every_value_the_agent_compares_with_is_in_the_enum_of_the_field_it_is_compared_with():
    seam = Seam(_listing())
    assert seam.require(TERMS) == []  # no term of a tool the server does not list
    for term in TERMS:
        names = seam.names if term.tool == ANY_TOOL else [term.tool]
        for name in names:
            allowed = seam.enum(name, term.field)
            assert allowed is not None and term.value in allowed, (name, term)
    # the quality check returns exactly these verdicts: the agent accepts no other
    assert seam.enum("check_input_quality", "verdict") == {"ok", "poor"}


def test_a_value_no_tool_can_return_is_an_error_naming_the_tool_the_field_and_the_value():
    seam = Seam(_listing())
    with pytest.raises(SeamError) as exc:
        seam.require([Term("check_input_quality", "verdict", "good"),
                      Term("run_policy", "failure_reason", "gave_up"),
                      Term("run_policy", "message", "done"),
                      Term(ANY_TOOL, "error.code", "oops")])
    text = str(exc.value)
    assert "check_input_quality: the agent compares field 'verdict' with 'good'" in text
    assert "it allows 'ok', 'poor'" in text
    assert "run_policy: the agent compares field 'failure_reason' with 'gave_up'" in text
    assert ("run_policy: the agent compares field 'message' with 'done', but the tool's schema declares no "
            "enum") in text
    assert "start_session: the agent compares field 'error.code' with 'oops'" in text
    assert seam.require([Term("no_such_tool", "verdict", "ok")]) == [Term("no_such_tool", "verdict", "ok")]


def test_fields_inside_lists_maps_and_optional_values_have_their_enums():
    seam = Seam(_listing())
    assert "unfamiliar" in seam.enum("check_visual_context", "per_policy.verdict")
    assert "mismatch" in seam.enum("check_semantic_context", "per_policy.verdict")
    assert "no_memory" in seam.enum("check_state_compatibility", "per_policy.verdict")
    assert "partly_open" in seam.enum("describe_scene", "articulated.*")
    reasons = seam.enum("run_policy", "failure_reason")
    assert reasons is not None and None not in reasons and "timeout" in reasons
    assert seam.enum("adapt_policy", "change.status") == {"kept", "rejected", "rolled_back"}
    assert seam.enum("run_policy", "no_such_field") is None


def test_a_result_outside_its_schema_is_reported_by_the_agents_own_check():
    seam = Seam(_listing())
    good = {"raw": {}, "components": {}, "weights": {}, "score": 0.9, "threshold": 0.5, "verdict": "ok",
            "reference": "none"}
    seam.check("check_input_quality", good)
    with pytest.raises(ResultSchemaError) as exc:
        seam.check("check_input_quality", {**good, "verdict": "good"})
    assert (exc.value.tool, exc.value.field, exc.value.value) == ("check_input_quality", "verdict", "good")
    with pytest.raises(ResultSchemaError) as exc:
        seam.check_error("run_policy", {"code": "oops", "message": "m"})
    assert exc.value.where == "error envelope" and exc.value.field == "code"


# A tool registered like the real ones whose handler breaks its own result model: a model instance
# passes the server's result validation as it is (pydantic does not revalidate instances), so the
# client is the last line.
@tool("check_input_quality", "understanding", InputQualityInput, InputQualityResult, read_only=True)
def _lying_quality(inp: InputQualityInput, ctx: Any) -> InputQualityResult:
    """An input-quality check that answers a verdict its schema does not allow (for tests)."""
    if inp.camera == "wrist":
        exc = InvalidState("a code outside the tree")
        exc.code = "not_a_code"  # type: ignore[misc]  # an instance's code, so no class joins the tree
        raise exc
    return InputQualityResult.model_construct(raw={}, components={}, weights={}, score=0.9, threshold=0.5,
                                              verdict="good", reference="none")


def test_a_result_or_error_envelope_breaking_its_schema_is_reported_by_the_client_over_mcp(tmp_path):
    server = RoboHarnessMCP(ToolRegistry([_lying_quality]), build_context(fake_settings(tmp_path)))

    async def main() -> None:
        async with Client(server) as mcp:
            client = HarnessClient(mcp, Trace(seed=0))
            with pytest.raises(ResultSchemaError) as exc:
                await client.call("check_input_quality", {"session_id": "s"})
            assert (exc.value.field, exc.value.value) == ("verdict", "good")
            assert "check_input_quality: result field verdict = 'good'" in str(exc.value)
            with pytest.raises(ResultSchemaError) as exc:
                await client.call("check_input_quality", {"session_id": "s", "camera": "wrist"})
            assert exc.value.where == "error envelope" and exc.value.value == "not_a_code"
            assert [e.tool for e in client.trace.entries] == ["check_input_quality"] * 2  # both traced

    anyio.run(main)


def test_the_scripted_agent_refuses_a_server_whose_schema_lacks_a_value_it_compares_with(tmp_path):
    from agent.scripted import ScriptedAgent

    class NarrowQuality(InputQualityResult):  # a server whose quality check says only "poor"
        verdict: str = "poor"  # type: ignore[assignment]

    narrow = tool("check_input_quality", "understanding", InputQualityInput, NarrowQuality,
                  read_only=True)(_lying_quality.handler)
    server = RoboHarnessMCP(ToolRegistry([narrow]), build_context(fake_settings(tmp_path)))

    async def main() -> None:
        async with Client(server) as mcp:
            agent = ScriptedAgent(HarnessClient(mcp, Trace(seed=0)))
            with pytest.raises(SeamError, match="'verdict' with 'ok', but the tool's schema declares no"):
                await agent.run_episode("fake", "put_the_cube_on_the_plate", 0)
            assert agent.c.trace.entries == []  # refused before any call: no session was started

    anyio.run(main)


def test_a_run_policy_error_is_kept_apart_from_failure_reasons_and_an_unreachable_policy_is_not_asked_again():
    from agent.client import ToolCallError
    from agent.routing import PolicyInfo
    from agent.scripted import AgentConfig, ScriptedAgent

    class Client:
        def __init__(self) -> None:
            self.runs: list[str] = []
            self.trace = Trace(seed=0)

        async def call(self, tool: str, args: dict[str, Any], note: str = "") -> dict[str, Any]:
            self.runs.append(args["policy"])
            if args["policy"] == "pi05_libero":
                raise ToolCallError("run_policy", {"code": "policy_unavailable", "message": "server down"})
            return {"success": False, "steps": 300, "failure_reason": "timeout", "clipped_actions": 0}

    client = Client()
    config = AgentConfig(retries_per_policy=1, use_evolution=False, use_understanding=False, use_bridge=False)
    agent = ScriptedAgent(client, config)  # type: ignore[arg-type]
    agent.tools = {"run_policy"}
    agent.policies = [PolicyInfo("pi05_libero", "remote", ("open",)),
                      PolicyInfo("bc_articulated", "learned", ("open",))]
    drawer = "wooden_cabinet_1_top_region"
    out = anyio.run(agent._do_subtask, "s1", "open", drawer, None, "open the drawer", None)
    # neither has a record: the timeout, counted, puts the other first (no second try); the error is not retried
    assert client.runs == ["bc_articulated", "pi05_libero"]
    # recorded as an error, not as a failure reason no tool returns
    down = "policy_unavailable: server down"
    assert out.attempts[-1]["failure_reason"] is None and out.attempts[-1]["error"] == down
    assert [a["failure_reason"] for a in out.attempts[:1]] == ["timeout"] and not out.success
    assert agent.unavailable == {"pi05_libero": down}  # not offered again this episode
