"""`roboharness eval` on its executors: the same real episodes give the same results on the process
pool and on a local Ray cluster (2 CPUs); a lost episode is recorded, left out and run again on
resume; with a PostgreSQL memory each ablation learns in its own copy of the bank."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from lab.eval.run import Job, ablation_bank, read_results, record_of
from lab.executor import Outcome
from memory_store.db import MemoryStore
from tests.memory_store.conftest import SYN_TEXT, SYN_VIS, make_record

TASK = "put_the_bowl_on_the_plate"


def _args(out, executor: str) -> argparse.Namespace:
    return argparse.Namespace(suite="libero_goal", episodes=2, task=[TASK], category=None, ablation=["full"],
                              workers=2, seed=0, split="dev", out=str(out), shared_home=False, no_traces=True,
                              executor=executor, address=None, episode_cpus=1.0, episode_memory_gb=3.0)


def _outcome(rec: dict) -> tuple:
    steps = [(s["instruction"], s["policy"], s["success"]) for s in rec["subtasks"]]
    return rec["success"], round(rec["progress"], 6), steps, rec.get("final_predicates"), rec.get("error")


@pytest.mark.sim
def test_ray_and_the_process_pool_give_the_same_results_on_the_same_seeds(tmp_path, monkeypatch, ray_cluster):
    from lab.eval.run import main

    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("ROBOHARNESS_HOME", str(home))
    results = {}
    for executor in ("pool", "ray"):
        assert main(_args(tmp_path / executor, executor)) == 0
        lines = [json.loads(line) for line in (tmp_path / executor / "results.jsonl").read_text().splitlines()]
        assert len(lines) == 2 and all(r["attempts"] == 1 and not r.get("lost") for r in lines)
        results[executor] = {r["key"]: _outcome(r) for r in lines}
    assert set(results["ray"]) == {f"full|libero_goal|{TASK}|{k}|nominal" for k in (0, 1)}
    assert results["ray"] == results["pool"]
    assert any(ok for ok, *_ in results["ray"].values())  # real episodes, not two identical failures


def test_a_lost_episode_is_recorded_and_runs_again_on_resume(tmp_path):
    job = Job("libero_goal", TASK, 3, "full")
    rec = record_of(Outcome(0, job, error="worker lost (WorkerCrashedError); then worker lost", lost=True,
                            attempts=2))
    assert rec["lost"] and rec["key"] == job.key and rec["attempts"] == 2 and "WorkerCrashedError" in rec["error"]
    kept = {**rec, "key": "full|libero_goal|x|0|nominal", "lost": False, "success": True}
    retried = record_of(Outcome(1, job, {**_identity_like(job), "success": True, "progress": 1.0, "subtasks": []},
                                attempts=2, first_loss="worker process died"))
    assert retried["attempts"] == 2 and retried["first_loss"] == "worker process died"
    path = tmp_path / "results.jsonl"
    path.write_text("\n".join(json.dumps(r) for r in (rec, kept)) + "\n")
    assert list(read_results(path)) == ["full|libero_goal|x|0|nominal"]  # the lost one is to run again
    with path.open("a") as f:
        f.write(json.dumps(retried) + "\n")
    assert read_results(path)[job.key]["success"] is True


def _identity_like(job: Job) -> dict:
    return {"key": job.key, "ablation": job.ablation, "suite": job.suite, "task": job.task, "seed": job.seed}


def test_each_ablation_gets_its_own_copy_of_a_postgresql_bank(tmp_path, monkeypatch, pg_cluster):
    url = pg_cluster.new_bank_url("user")
    rng = np.random.default_rng(0)
    with MemoryStore(url, SYN_TEXT, SYN_VIS) as store:
        store.add_trajectory(make_record(rng, n=4), text_embeddings={"put the bowl on the plate": np.ones(32)},
                             visual_embeddings=rng.normal(size=(4, 16)))
    monkeypatch.setenv("ROBOHARNESS_MEMORY_URL", url)
    full, only = ablation_bank(tmp_path / "run", "full"), ablation_bank(tmp_path / "run", "only:tamp")
    assert len({url, full, only}) == 3 and "only_tamp" in only
    assert ablation_bank(tmp_path / "run", "full") == full  # a resumed run finds its bank again
    assert ablation_bank(tmp_path / "other_run", "full") != full  # another run's ablations are apart
    with MemoryStore(full, SYN_TEXT, SYN_VIS) as a:
        a.add_trajectory(make_record(rng, n=2), text_embeddings={"put the bowl on the plate": np.ones(32)},
                         visual_embeddings=rng.normal(size=(2, 16)))
        assert a.counts()["trajectories"] == 2
    for other in (url, only):
        with MemoryStore(other, SYN_TEXT, SYN_VIS) as b:
            assert b.counts()["trajectories"] == 1  # what one ablation learns, the others and the user do not
    monkeypatch.delenv("ROBOHARNESS_MEMORY_URL")
    assert ablation_bank(tmp_path / "run", "full") is None
