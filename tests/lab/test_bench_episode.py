"""``roboharness bench episode``: the outcome fingerprint, the before/after comparison and the rate
figures, on hand-made traces; the quick run itself on LIBERO (slow)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lab.bench import episode as bench


def _episode(task: str, calls: list[str], rollouts: list[str], success: bool = True) -> dict:
    fp = {"calls": calls, "rollouts": rollouts}
    fp["episode"] = bench._digest([calls, rollouts, success])
    return {"task": task, "seed": 0, "success": success, "fingerprint": fp,
            "calls": [{"tool": f"tool{k}"} for k in range(len(calls))]}


def _write(path: Path, episodes: list[dict]) -> Path:
    path.write_text(json.dumps({"figures": {"episodes": episodes}}))
    return path


def test_the_fingerprint_leaves_out_timings_and_random_ids() -> None:
    a = {"session_id": "0123456789ab", "duration_s": 1.5, "steps": 12, "bridge": "br-0123456789",
         "nested": [{"t": 0.1, "success": True}]}
    b = {"session_id": "ffffffffffff", "duration_s": 9.0, "steps": 12, "bridge": "br-abcdefabcd",
         "nested": [{"t": 7.0, "success": True}]}
    assert bench._digest(bench._canonical(a)) == bench._digest(bench._canonical(b))
    b["steps"] = 13
    assert bench._digest(bench._canonical(a)) != bench._digest(bench._canonical(b))


def test_compare_is_silent_on_same_outcomes_and_names_the_first_call_that_differs(tmp_path: Path) -> None:
    one = _write(tmp_path / "a.json", [_episode("lh09", ["x", "y", "z"], ["r"])])
    same = _write(tmp_path / "b.json", [_episode("lh09", ["x", "y", "z"], ["r"])])
    other = _write(tmp_path / "c.json", [_episode("lh09", ["x", "q", "z"], ["r"])])
    rollout = _write(tmp_path / "d.json", [_episode("lh09", ["x", "y", "z"], ["s"])])
    assert bench.compare(one, same) == []
    assert bench.compare(one, other) == ["lh09 seed 0: calls differ from call 1 (tool1)"]
    assert bench.compare(one, rollout) == ["lh09 seed 0: stored rollout 0 differs"]
    assert bench.main(["--compare", str(one), str(same)]) == 0
    assert bench.main(["--compare", str(one), str(other)]) == 1


def test_each_client_call_gets_its_handlers_timing_and_cached_calls_none() -> None:
    trace = [{"tool": "get_policy_card", "seconds": 0.01, "result": {}},
             {"tool": "get_policy_card", "seconds": 0.001, "result": {}},  # answered from a cache
             {"tool": "run_policy", "seconds": 2.0, "result": {"steps": 40}}]
    handled = [bench._Call("get_policy_card", 0.008, {}), bench._Call("run_policy", 1.9, {"sim_step": (1.5, 40)})]
    rows = bench._pair(trace, handled)
    assert [("handler_s" in r) for r in rows] == [True, False, True]
    assert rows[2]["steps"] == 40 and rows[2]["phases"] == {"sim_step": [1.5, 40]}


def _run(*calls: dict, task: str = "lh09", built: bool = True) -> bench.EpisodeRun:
    """An lh episode of 110 env steps replayed raw at 20 ms a step, with these client calls."""
    return bench.EpisodeRun(spec=bench.EpisodeSpec("roboharness_lh", task, 0), success=True, progress=1.0,
                            wall_s=10.0, env_steps=110, raw_s_per_step=0.02, built_scene=built, calls=list(calls))


def test_the_step_rate_is_set_against_the_raw_rate_of_the_same_steps() -> None:
    run = _run({"tool": "run_policy", "seconds": 2.5, "steps": 100,
                "phases": {"sim_step": [2.0, 100], "perception": [0.25, 100]}})
    rows, figures = bench._rate_rows([run])
    assert figures["run_policy_vs_raw"] == pytest.approx(0.8)  # 100 raw steps = 2.0 s against 2.5 s
    assert rows[0]["met"] == "no"
    assert figures["run_policy_phases"] == pytest.approx({"sim_step": 0.8, "perception": 0.1, "other": 0.1})
    (episode_row,), _ = bench._episode_rows([run])
    assert episode_row["ratio"] == pytest.approx(10.0 / 2.2) and episode_row["met"] == "no"


def test_a_filmed_call_is_also_set_against_raw_without_its_film_frames() -> None:
    run = _run({"tool": "run_policy", "seconds": 2.5, "steps": 100,
                "phases": {"sim_step": [2.0, 100], "film": [0.2, 25]}})
    rows, figures = bench._rate_rows([run])
    assert figures["run_policy_vs_raw"] == pytest.approx(0.8)
    assert figures["run_policy_unfilmed_vs_raw"] == pytest.approx(2.0 / 2.3)
    assert [r["met"] for r in rows[:2]] == ["no", "yes"]
    assert figures["run_policy_phases"]["film"] == pytest.approx(0.08)


@pytest.mark.sim
@pytest.mark.slow
def test_the_quick_run_measures_one_episode_against_its_physics() -> None:
    report = bench.run(quick=True)
    (ep,) = report.figures["episodes"]
    assert ep["success"] and ep["env_steps"] > bench.SETTLE_STEPS
    assert 0 < ep["raw_s_per_step"] < 1.0 and ep["fingerprint"]["episode"]
    assert report.figures["run_policy_vs_raw"] > 0
    assert any(r["what"].startswith("run_policy: steps/s") for r in report.rows)


def test_a_built_start_is_set_against_the_bare_build_with_and_without_its_first_frame() -> None:
    def run(task: str, start_s: float, built: bool) -> bench.EpisodeRun:
        return _run({"tool": "start_session", "seconds": start_s, "steps": 0}, task=task, built=built)

    runs = [run("a", 9.0, True), run("b", 3.0, True), run("b", 0.5, False)]  # the first start is the process's
    rows, figures = bench._start_rows(runs, {"a": (1.0, 1.0), "b": (1.0, 1.5)})
    assert figures["start_session_built_vs_build"] == pytest.approx(3.0)
    assert figures["start_session_built_vs_build_and_frame"] == pytest.approx(1.2)
    assert figures["start_session_reused_vs_build"] == pytest.approx(0.5)
    assert [r["met"] for r in rows] == ["no", "yes", ""]
