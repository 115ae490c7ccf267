"""The evaluation maths and report writing (episodes themselves are tested end to end elsewhere)."""

import json

from core.stats import mean_ci, wilson
from lab.eval.run import summarize, write_outputs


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
        {"ablation": "full", "task": "lh01", "key": "lh01/1", "success": False, "progress": 0.5, "subtasks": [],
         "final_predicates": [{"predicate": "(Open drawer_1)", "satisfied": True},
                              {"predicate": "(In bowl_1 drawer_1)", "satisfied": False}]},
        {"ablation": "no_bridge", "task": "lh01", "success": False, "progress": 0.25, "subtasks": []},
    ]
    s = summarize(results)
    full = next(r for r in s["overall"] if r["ablation"] == "full")
    assert full["n"] == 2 and full["success"] == 0.5 and abs(full["progress"] - 0.75) < 1e-9
    assert s["policy_usage"][0]["tamp"] == 0.5
    assert [(f["key"], f["not holding at the end"]) for f in s["failures"] if f["ablation"] == "full"] == \
        [("lh01/1", "(In bowl_1 drawer_1)")]
    write_outputs(tmp_path, s)
    assert json.loads((tmp_path / "summary.json").read_text())["overall"]
    assert "| ablation |" in (tmp_path / "tables.md").read_text()
    assert "(In bowl_1 drawer_1)" in (tmp_path / "tables.md").read_text()
    assert (tmp_path / "success_per_class.png").stat().st_size > 1000


def _ep(ablation, task, seed, success, progress, ctx=None, policies=()):
    return {"ablation": ablation, "suite": "s", "task": task, "seed": seed, "success": success,
            "progress": progress, "perturbation": ctx,
            "subtasks": [{"success": success, "attempts": [{"policy": p} for p in policies]}]}


def test_ablation_cost_is_paired_on_task_seed_and_context():
    results = [_ep("full", "a", 0, True, 1.0), _ep("full", "a", 1, True, 1.0), _ep("full", "b", 0, False, 0.5),
               _ep("no_bridge", "a", 0, False, 0.5), _ep("no_bridge", "a", 1, True, 1.0),
               _ep("no_bridge", "b", 0, False, 0.0),
               _ep("no_bridge", "c", 9, True, 1.0)]  # no full partner: left out of the pairing
    (row,) = summarize(results)["ablation_costs"]
    assert row["paired_episodes"] == 3
    assert row["success_cost_points"] == round(100 / 3, 1)
    assert row["progress_cost_points"] == round(100 * (0.5 + 0 + 0.5) / 3, 1)
    assert (row["only_full_succeeded"], row["only_ablation_succeeded"]) == (1, 0)
    assert row["mcnemar_p"] == 1.0  # one discordant pair proves nothing


def test_fig3_and_best_single_compare_within_each_context():
    results = [_ep("full", "a", 0, True, 1.0, "camera", ["tamp", "bc_pickplace", "tamp", "tamp"]),
               _ep("only:bc_pickplace", "a", 0, False, 0.25, "camera", ["bc_pickplace"]),
               _ep("only:tamp", "a", 0, True, 1.0, "camera", ["tamp"]),
               _ep("full", "a", 0, False, 0.5, "lighting", ["bc_pickplace"]),
               _ep("only:tamp", "a", 0, True, 1.0, "lighting", ["tamp"])]
    s = summarize(results)
    fig3 = {(r["policy"], r["context"]): r for r in s["invocation_vs_standalone"]}
    assert fig3[("bc_pickplace", "camera")]["invocation_ratio_full"] == 0.25
    assert fig3[("tamp", "camera")]["standalone_episode_success"] == 1.0
    assert ("bc_pickplace", "lighting") not in fig3  # no standalone run there
    best = {r["context"]: r for r in s["full_vs_best_single"]}
    assert best["camera"]["full_at_least_as_good"] is True
    assert best["lighting"]["full_at_least_as_good"] is False and best["lighting"]["best_single"] == "only:tamp"


def test_each_ablation_gets_its_own_copy_of_the_data_home(tmp_path, monkeypatch):
    from lab.eval.run import ablation_home

    base = tmp_path / "base"
    (base / "resources").mkdir(parents=True)
    (base / "memory.sqlite").write_bytes(b"db")
    monkeypatch.setenv("ROBOHARNESS_HOME", str(base))
    a = ablation_home(tmp_path / "out", "only:tamp")
    b = ablation_home(tmp_path / "out", "full")
    assert a != b and (a / "memory.sqlite").read_bytes() == b"db"
    assert not (a / "resources").exists()
    (a / "memory.sqlite").write_bytes(b"changed")
    assert ablation_home(tmp_path / "out", "only:tamp").joinpath("memory.sqlite").read_bytes() == b"changed"
    assert (base / "memory.sqlite").read_bytes() == b"db"


def test_perturbation_jobs_can_be_limited_to_categories_and_an_unknown_one_is_refused():
    import pytest

    from lab.eval.run import make_jobs

    jobs = make_jobs("perturbation", 2, ["full", "only:tamp"], 0, categories=["language"])
    assert len(jobs) == 4 and {j.perturbation[0] for j in jobs} == {"language"}
    assert len(make_jobs("perturbation", 1, ["full"], 0)) == 7  # every category by default
    with pytest.raises(SystemExit, match="unknown perturbation category"):
        make_jobs("perturbation", 1, ["full"], 0, categories=["fog"])


def test_an_episode_error_names_the_exception_inside_the_task_groups():
    from lab.eval.run import describe_error

    def boom() -> None:
        raise KeyError("card")

    try:
        try:
            boom()
        except KeyError as inner:
            raise ExceptionGroup("unhandled errors in a TaskGroup", [ExceptionGroup("nested", [inner])]) from None
    except ExceptionGroup as exc:
        text = describe_error(exc)
    assert text.startswith("KeyError: 'card' (at test_evaluate.py:")
    assert describe_error(ValueError("plain")) == "ValueError: plain"
