"""A scripted-agent episode end to end: MCP client session → tools → policy → MuJoCo → memory.

Success comes from the simulator's goal predicates (LIBERO's BDDL checks), read by the evaluator from
the in-process server once the agent is done: the agent's server offers no goal tool.
"""

import json

import pytest

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    from lab.eval.episode import run_episode

    out = tmp_path_factory.mktemp("episode")
    lines = []
    report = run_episode("libero_goal", "put_the_bowl_on_the_plate", 0, out_dir=out, log=lines.append)
    return report, out, lines


def test_the_agent_solves_a_libero_pick_and_place_through_mcp(episode):
    report, _, _ = episode
    assert report.error is None
    assert report.success is True and report.progress == 1.0
    assert [s.skill for s in report.subtasks] == ["pick_place_on"]
    assert report.subtasks[0].obj.startswith("akita_black_bowl") and report.subtasks[0].target.startswith("plate")


def test_the_evaluator_records_the_final_goal_predicates_and_the_agent_never_sees_them(episode):
    report, out, _ = episode
    (goal,) = report.final_predicates
    assert goal == {"predicate": f"(On {report.subtasks[0].obj} {report.subtasks[0].target})", "satisfied": True}
    assert json.loads((out / "report.json").read_text())["final_predicates"] == [goal]
    # the agent asked nothing about the goal: no goal tool was offered, nothing in its calls names one
    trace = json.loads((out / "trace.json").read_text())
    assert "get_goal_status" not in {c["tool"] for c in trace["calls"]}
    assert "final_predicates" not in json.dumps(trace["calls"])
    assert trace["meta"]["score"] == {"success": True, "progress": 1.0}  # the evaluator's, kept for replay


def test_the_trace_records_every_call_and_the_routing_reasons(episode):
    report, out, _ = episode
    trace = json.loads((out / "trace.json").read_text())
    tools = [c["tool"] for c in trace["calls"]]
    assert tools[0] == "start_session" and "describe_scene" in tools and "run_policy" in tools
    assert tools[-1] == "end_session"
    routes = [d for d in trace["decisions"] if d["kind"] == "route"]
    assert routes and routes[-1]["policy"] == report.subtasks[0].policy and routes[-1]["reasons"]
    assert (out / "report.md").read_text().startswith("# Episode libero_goal/put_the_bowl_on_the_plate")


def test_replaying_the_trace_reproduces_the_episode(episode):
    from lab.eval.replay import replay

    _, out, _ = episode
    result = replay(out / "trace.json")
    assert result["fields_compared"] >= 6
    assert result["reproduced"], result["mismatches"]


def test_a_memory_read_that_differs_at_replay_is_reported_not_a_failure(tmp_path):
    from lab.eval.replay import MEMORY_READS, replay

    assert "check_visual_context" in MEMORY_READS and "run_policy" not in MEMORY_READS
    trace = {"seed": 0, "calls": [
        {"index": 0, "tool": "list_policies", "arguments": {}, "result": {"policies": []}, "error": None},
        {"index": 1, "tool": "retrieve_memory", "arguments": {"instruction": "put the bowl on the plate"},
         "result": None, "error": {"code": "invalid_state", "message": "recorded on an empty memory"}}]}
    path = tmp_path / "trace.json"
    path.write_text(json.dumps(trace))
    out = replay(path)
    assert out["calls"] == 2
    assert all(m["tool"] != "retrieve_memory" for m in out["mismatches"])


def test_without_understanding_the_agent_calls_no_understanding_tool_and_still_plans_from_names(tmp_path):
    """The paper's ablation removes the understanding group: the agent grounds from start_session's names
    (agent/grounding.py: blind_scene). An unambiguous instruction still succeeds."""
    from agent.outcomes import AgentConfig
    from lab.eval.episode import run_episode
    from tools.catalog import build_registry

    understanding = {t.name for t in build_registry() if t.group == "understanding"}
    assert {"describe_scene", "check_semantic_context"} <= understanding
    report = run_episode("libero_goal", "put_the_bowl_on_the_plate", 0, out_dir=tmp_path,
                         config=AgentConfig.ablation("no_understanding"))
    calls = [c["tool"] for c in json.loads((tmp_path / "trace.json").read_text())["calls"]]
    assert "run_policy" in calls and not understanding & set(calls)
    assert report.error is None and report.success is True
