"""The evaluation maths and report writing (episodes themselves are tested end to end elsewhere)."""

import json

from agent.evaluate import summarize, write_outputs
from core.stats import mean_ci, wilson


def test_wilson_interval_brackets_the_rate_and_shrinks_with_n():
    lo, hi = wilson(9, 10)
    assert lo < 0.9 < hi
    lo2, hi2 = wilson(90, 100)
    assert hi2 - lo2 < hi - lo
    assert wilson(0, 0) == (0.0, 1.0)


def test_mean_ci_of_constant_values_is_a_point():
    assert mean_ci([0.5, 0.5, 0.5]) == (0.5, 0.5, 0.5)


def test_summary_tables_and_plot(tmp_path):
    results = [
        {"ablation": "full", "task": "lh01", "success": True, "progress": 1.0,
         "subtasks": [{"attempts": [{"policy": "tamp"}, {"policy": "bc_articulated"}]}]},
        {"ablation": "full", "task": "lh01", "success": False, "progress": 0.5, "subtasks": []},
        {"ablation": "no_bridge", "task": "lh01", "success": False, "progress": 0.25, "subtasks": []},
    ]
    s = summarize(results)
    full = next(r for r in s["overall"] if r["ablation"] == "full")
    assert full["n"] == 2 and full["success"] == 0.5 and abs(full["progress"] - 0.75) < 1e-9
    assert s["policy_usage"][0]["tamp"] == 0.5
    write_outputs(tmp_path, s)
    assert json.loads((tmp_path / "summary.json").read_text())["overall"]
    assert "| ablation |" in (tmp_path / "tables.md").read_text()
    assert (tmp_path / "success_per_class.png").stat().st_size > 1000
