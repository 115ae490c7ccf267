"""A run that undoes an earlier subtask (run_policy's ``undid``: the pudding set in the pan pushed the
butter out) makes the agent redo that subtask at its end-of-plan check; a deliberate undoing (the drawer
it opened, closed by a later subtask) does not.

The client answers the tools in the shapes the real ones return (as in test_prerequisites.py)."""

from __future__ import annotations

from typing import Any

import anyio

from agent.outcomes import EpisodeReport
from agent.routing import PolicyInfo
from agent.scripted import AgentConfig, ScriptedAgent

from .tool_fakes import FakeTools

PAN, TOP = "chefmate_8_frypan_1", "wooden_cabinet_1_top_region"
BUTTER, PUDDING = f"(On butter_1 {PAN})", f"(On chocolate_pudding_1 {PAN})"
SCENE = {"objects": [{"name": "butter_1", "position": [0.0, 0.0, 0.92], "on": PAN},
                     {"name": "chocolate_pudding_1", "position": [0.0, 0.02, 0.93], "on": PAN},
                     {"name": PAN, "position": [0.0, 0.0, 0.90]}],
         "regions": [{"name": TOP, "owner": "wooden_cabinet_1", "state": "closed", "position": [0.0, -0.3, 1.0]}],
         "articulated": {TOP: "closed"}}


def ok(predicate: str, undid: list[str] = ()) -> dict[str, Any]:
    return {"success": True, "steps": 120, "failure_reason": None, "clipped_actions": 0, "predicate": predicate,
            "undid": list(undid)}


def run(steps: list[tuple[str, str, str | None, str]], runs: list[Any]) -> tuple[EpisodeReport, FakeTools]:
    tools = FakeTools(runs, SCENE)
    agent = ScriptedAgent(tools, AgentConfig(use_bridge=False, use_evolution=False, use_understanding=False))  # type: ignore[arg-type]
    agent.policies = [PolicyInfo("tamp", "tamp", ("pick_place_on", "open", "close"), starts_anywhere=True)]
    report = EpisodeReport("s", "t", 0, "", [])

    async def main() -> None:
        for skill, obj, target, text in steps:
            report.subtasks.append(await agent._do_subtask("s1", skill, obj, target, text, None))
        await agent._repair("s1", report, None)

    anyio.run(main)
    return report, tools


def ran(tools: FakeTools) -> list[str]:
    return [a["subtask"]["obj"] for t, a in tools.calls if t == "run_policy"]


def test_an_earlier_subtask_a_later_run_undid_is_redone_at_the_end():
    report, tools = run([("pick_place_on", "butter_1", PAN, "put the butter in the pan"),
                         ("pick_place_on", "chocolate_pudding_1", PAN, "put the pudding in the pan")],
                        [ok(BUTTER), ok(PUDDING, [BUTTER]), ok(BUTTER)])
    assert ran(tools) == ["butter_1", "chocolate_pudding_1", "butter_1"]
    assert [r.obj for r in report.repairs] == ["butter_1"] and report.repairs[0].success
    assert any(d["kind"] == "undone" and d["predicate"] == BUTTER for d in tools.trace.decisions)


def test_closing_the_drawer_an_earlier_subtask_opened_is_not_damage():
    middle = "wooden_cabinet_1_middle_region"  # a drawer the scene description does not list: only undid counts
    report, tools = run([("open", middle, None, "open the drawer"), ("close", middle, None, "close the drawer")],
                        [ok(f"(Open {middle})"), ok(f"(Close {middle})", [f"(Open {middle})"])])
    assert ran(tools) == [middle, middle] and report.repairs == []
