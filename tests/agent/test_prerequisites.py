"""A policy's refusal that names a missing state another skill gives (TAMP: the drawer the bowl lies in
was pushed half shut) makes the agent do that skill as a subtask of its own, once, then try again.

The client answers the tools in the shapes the real ones return; what is under test is what the agent
calls, in which order, and what it records."""

from __future__ import annotations

from typing import Any

import anyio

from agent.grounding import opener_of, scene_from_description
from agent.routing import PolicyInfo
from agent.scripted import AgentConfig, ScriptedAgent

from .tool_fakes import FakeTools

TOP = "wooden_cabinet_1_top_region"
SCENE = {"objects": [{"name": "akita_black_bowl_1", "position": [0.0, -0.2, 1.06], "inside": TOP},
                     {"name": "plate_1", "position": [0.04, 0.2, 0.90]}],
         "regions": [{"name": TOP, "owner": "wooden_cabinet_1", "state": "closed", "position": [0.0, -0.3, 1.0]},
                     {"name": "microwave_1_heating_region", "owner": "microwave_1", "state": "closed"},
                     {"name": "plate_1_top", "owner": "plate_1"}],
         "articulated": {TOP: "closed", "microwave_1": "closed"}}
BLOCKED = {"success": False, "steps": 0, "failure_reason": "out_of_competence", "clipped_actions": 0,
           "message": f"the TAMP planner found no plan: ... it needs (is-open {TOP})", "blocked_by": [["is-open", TOP]]}
OK = {"success": True, "steps": 120, "failure_reason": None, "clipped_actions": 0}
FAIL = {"success": False, "steps": 400, "failure_reason": "timeout", "clipped_actions": 0}
POLICIES = [PolicyInfo("tamp", "tamp", ("pick_place_on", "pick_place_in"), starts_anywhere=True),
            PolicyInfo("bc_articulated", "learned", ("open", "close"))]


def episode(runs: list[Any]) -> tuple[Any, FakeTools]:
    tools = FakeTools(runs, SCENE)
    agent = ScriptedAgent(tools, AgentConfig(use_bridge=False, use_evolution=False, use_understanding=False,
                                             verify_at_end=False))  # type: ignore[arg-type]
    agent.policies = list(POLICIES)

    async def main() -> Any:
        return await agent._do_subtask("s1", "pick_place_on", "akita_black_bowl_1", "plate_1",
                                       "put the black bowl on the plate", None)

    return anyio.run(main), tools


def ran(tools: FakeTools) -> list[tuple[str, str]]:
    return [(a["policy"], a["subtask"]["skill"]) for t, a in tools.calls if t == "run_policy"]


def test_a_drawer_pushed_shut_over_the_object_is_opened_first_then_the_planner_tries_again():
    out, tools = episode([BLOCKED, OK, OK])
    assert ran(tools) == [("tamp", "pick_place_on"), ("bc_articulated", "open"), ("tamp", "pick_place_on")]
    opened = next(a["subtask"] for t, a in tools.calls if t == "run_policy" and a["policy"] == "bc_articulated")
    assert opened["obj"] == TOP and opened["instruction"] == "open the top drawer of the cabinet"
    assert out.success and [p["skill"] for p in out.prerequisites] == ["open"] and out.prerequisites[0]["success"]
    assert [d["kind"] for d in tools.trace.decisions].count("prerequisite") == 1


def test_a_prerequisite_that_fails_is_recorded_and_not_retried_forever():
    out, tools = episode([BLOCKED, FAIL, FAIL, FAIL])
    assert ran(tools)[:2] == [("tamp", "pick_place_on"), ("bc_articulated", "open")]
    assert ran(tools).count(("tamp", "pick_place_on")) == 1  # the planner is not asked again
    assert not out.success and len(out.prerequisites) == 1 and not out.prerequisites[0]["success"]


def test_what_opens_a_region_is_the_drawer_itself_or_its_articulated_owner():
    scene = scene_from_description(SCENE)
    assert opener_of(TOP, scene) == TOP
    assert opener_of("microwave_1_heating_region", scene) == "microwave_1"
    assert opener_of("plate_1_top", scene) is None and opener_of("nowhere", scene) is None
