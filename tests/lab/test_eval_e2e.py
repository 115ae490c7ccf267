"""`roboharness eval` end to end on one episode: worker → MCP client session → tools → policy → MuJoCo,
results.jsonl, tables, the episode's own trace, report and film, and resuming without re-running."""

import argparse
import json

import pytest

pytestmark = pytest.mark.sim


def test_one_episode_eval_keeps_its_trace_and_a_rerun_resumes(tmp_path, monkeypatch, capsys):
    from lab.eval.run import main

    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("ROBOHARNESS_HOME", str(home))
    out = tmp_path / "eval"
    args = argparse.Namespace(suite="libero_goal", episodes=1, task=["put_the_bowl_on_the_plate"], category=None,
                              ablation=["full"], workers=1, seed=0, out=str(out), shared_home=False, no_traces=False,
                              split="dev")
    assert main(args) == 0
    (rec,) = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert rec["success"] is True and rec["key"] == "full|libero_goal|put_the_bowl_on_the_plate|0|nominal"
    episode = out / "episodes" / "full" / "put_the_bowl_on_the_plate" / "seed0"
    trace = json.loads((episode / "trace.json").read_text())
    assert trace["calls"][0]["tool"] == "start_session" and rec["artifacts"]["trace"] == str(episode / "trace.json")
    assert (episode / "report.md").read_text().startswith("# Episode libero_goal/put_the_bowl_on_the_plate")
    assert rec["artifacts"]["video"] == str(episode / "episode.mp4") and rec["wall_s"] > 0  # filmed, timed
    assert trace["calls"][0]["arguments"]["init_state"] == 0  # LIBERO's fixed initial state 0 of dev
    assert "## Overall" in (out / "tables.md").read_text()
    capsys.readouterr()
    assert main(args) == 0  # resumes: nothing left to run, nothing appended
    assert "1 already done, 0 to run" in capsys.readouterr().out
    assert len((out / "results.jsonl").read_text().splitlines()) == 1
