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


def test_a_libero_suite_runs_its_fixed_initial_states_of_the_split():
    from lab.eval.run import make_jobs

    test = make_jobs("libero_goal", 5, ["full"], 0)
    assert len(test) == 50 and {j.seed for j in test} == {25, 26, 27, 28, 29}
    assert all(j.init_state == j.seed for j in test)
    dev = make_jobs("libero_goal", 3, ["full"], 0, split="dev", tasks_filter=["put_the_bowl_on_the_plate"])
    assert [(j.seed, j.init_state) for j in dev] == [(0, 0), (1, 1), (2, 2)]
    assert [j.seed for j in make_jobs("libero_goal", 2, ["full"], 2, tasks_filter=["turn_on_the_stove"])] == [27, 28]


def test_libero_means_the_four_standard_suites_and_libero_90_is_named():
    from lab.eval.run import make_jobs
    from sim.suites import STANDARD_SUITES

    jobs = make_jobs("libero", 5, ["full"], 0)
    assert len(jobs) == 200 and {j.suite for j in jobs} == set(STANDARD_SUITES)
    assert {j.seed for j in jobs} == set(range(25, 30))
    assert len(make_jobs("libero_90", 1, ["full"], 0)) == 90


def test_a_sampled_suite_runs_the_splits_seeds():
    from lab.eval.run import make_jobs

    test = make_jobs("roboharness_lh", 5, ["full", "no_bridge"], 0)
    assert len(test) == 100 and {j.seed for j in test} == set(range(1000, 1005))
    assert all(j.init_state is None for j in test)
    assert {j.seed for j in make_jobs("roboharness_lh", 3, ["full"], 0, split="dev")} == {0, 1, 2}


def test_asking_for_more_starts_than_the_split_has_is_refused():
    import pytest

    from core.errors import InvalidInput
    from lab.eval.run import make_jobs

    with pytest.raises(InvalidInput, match="25 initial states"):
        make_jobs("libero_goal", 26, ["full"], 0, split="dev")
    with pytest.raises(InvalidInput, match="dev split has seeds 0-999"):
        make_jobs("roboharness_lh", 2, ["full"], 999, split="dev")
    with pytest.raises(InvalidInput, match="split must be one of"):
        make_jobs("roboharness_lh", 1, ["full"], 0, split="train")


def test_the_worker_starts_a_libero_episode_from_its_initial_state(monkeypatch):
    import lab.eval.episode as episode
    from lab.eval.run import Job, run_job

    seen = {}

    class Report:
        def to_dict(self):
            return {"success": True, "progress": 1.0, "subtasks": []}

    def fake_run_episode(suite, task, seed, **kw):
        seen.update(suite=suite, seed=seed, init_state=kw.get("init_state"))
        return Report()

    monkeypatch.setattr(episode, "run_episode", fake_run_episode)
    rec = run_job(Job("libero_spatial", "some_task", 27, "full"))
    assert seen == {"suite": "libero_spatial", "seed": 27, "init_state": 27} and rec["success"] is True
    run_job(Job("roboharness_lh", "lh01_drawer_bowls", 1003, "full"))
    assert seen["init_state"] is None


def test_the_first_table_has_the_published_libero_shape():
    from lab.eval.report import benchmark_table
    from sim.suites import STANDARD_SUITES

    results = [{"ablation": "full", "suite": suite, "task": f"t{k % 2}", "seed": 25 + k // 2,
                "success": k < 4 - i, "progress": 1.0, "subtasks": []}
               for i, suite in enumerate(STANDARD_SUITES) for k in range(4)]
    rows = benchmark_table(results)
    assert [r["suite"] for r in rows] == [*STANDARD_SUITES, "average"]
    assert rows[0]["full: success % [95% CI]"] == "100.0 [51.0, 100.0]" and rows[0]["split"] == "test"
    assert rows[-1]["full: success % [95% CI]"].startswith("62.5 [")  # 10 of 16, pooled
    assert rows[0]["π0.5 (published)"] == 98.8 and rows[-1]["π0.5 (published)"] == 96.85
    assert rows[1]["OpenVLA-OFT (published)"] == "-" and rows[-1]["OpenVLA-OFT (published)"] == 97.1


def test_libero_s_own_criterion_stands_beside_success_where_episodes_record_it():
    """LIBERO's protocol counts an episode whose goal held after some step (it ends there); success asks the
    goal to hold at the end. A book that passes through its compartment's box on the way down and comes to
    rest below it is one, not the other. Runs from before the criterion was recorded get no column."""
    from lab.eval.report import benchmark_table, summarize

    def ep(seed, success, held):
        return {"ablation": "full", "suite": "libero_10", "task": "t", "seed": seed, "success": success,
                "progress": float(success), "subtasks": [], "goal_first_held_at": held}

    results = [ep(25, True, 140), ep(26, False, 212), ep(27, False, None), ep(28, True, 90)]
    row = benchmark_table(results)[0]
    assert row["full: success % [95% CI]"].startswith("50.0 [")
    assert row["full: goal held at some step (LIBERO's criterion) %"].startswith("75.0 [")
    assert summarize(results)["overall"][0]["held_some_step"] == 0.75
    old = [{k: v for k, v in r.items() if k != "goal_first_held_at"} for r in results]
    assert not any("LIBERO's criterion" in k for k in benchmark_table(old)[0])
    assert "held_some_step" not in summarize(old)["overall"][0]


def test_a_published_average_stands_only_beside_all_four_suites_and_each_row_names_its_split():
    from lab.eval.report import benchmark_table

    rows = benchmark_table([{"ablation": "full", "suite": "libero_goal", "task": "t", "seed": 3, "success": True},
                            {"ablation": "full", "suite": "roboharness_lh", "task": "lh01", "seed": 1000,
                             "success": False}])
    assert [(r["suite"], r["split"]) for r in rows] == [("libero_goal", "dev"), ("roboharness_lh", "test"),
                                                         ("average", "dev+test")]
    assert rows[-1]["π0.5 (published)"] == "-" and rows[1]["π0.5 (published)"] == "-"


def test_failed_episodes_get_a_contact_sheet_of_their_first_and_last_frames(tmp_path):
    import numpy as np
    from PIL import Image

    from sim.recording import EpisodeRecorder

    films = []
    for k in range(3):
        rec = EpisodeRecorder()
        for step in range(4):
            rec.add_frame(np.full((64, 64, 3), 40 * step + k, np.uint8), step)
        films.append(rec.save_video(tmp_path / f"ep{k}.mp4"))
    results = [
        {
            "ablation": "full",
            "suite": "libero_goal",
            "task": "t",
            "seed": 25 + k,
            "key": f"full|libero_goal|t|{25 + k}|nominal",
            "success": k == 0,
            "progress": 0.5,
            "subtasks": [],
            "artifacts": {"video": str(films[k])},
        }
        for k in range(3)
    ]
    s = summarize(results)
    write_outputs(tmp_path, s)
    assert s["contact_sheet"] == "failed_episodes.png"
    sheet = np.asarray(Image.open(tmp_path / "failed_episodes.png"))
    assert sheet.shape == (160, 4 * 160, 3)  # two failed episodes in one row, first and last frame each
    assert "![contact sheet](failed_episodes.png)" in (tmp_path / "tables.md").read_text()
    assert sheet[20, 60].mean() < sheet[20, 160 + 60].mean()  # the first frame is the darker one


def test_frames_carry_the_subtask_and_policy_that_run():
    import numpy as np

    from sim.recording import captioned

    frame = np.full((256, 256, 3), 200, np.uint8)
    out = captioned(frame, ["subtask: put the bowl on the plate", "policy: tamp"])
    assert out.shape == frame.shape and (out[-20:] != frame[-20:]).any() and (out[:100] == frame[:100]).all()
    assert captioned(frame, []) is frame
