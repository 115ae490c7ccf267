"""bc_libero's demonstrations are recorded on the executor the lab shares (lab/executor.py): one item per
task, picklable so a process pool or Ray can take it, and the episode a worker records is the one this
process records."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from lab.executor import PoolExecutor
from lab.train.libero_demos import DemoKey, TaskDemos, generate, record_task
from sim.suites import get_task


def test_an_item_and_its_function_survive_the_trip_to_a_worker(tmp_path):
    task = get_task("libero_goal", 1)
    work = TaskDemos(task, (DemoKey("libero_goal", 1, 0, "clean"),), 0.0, str(tmp_path))
    fn, back = pickle.loads(pickle.dumps((record_task, work)))
    assert fn is record_task and back == work


def test_generation_refuses_test_split_states(tmp_path):
    from core.errors import InvalidInput

    with pytest.raises(InvalidInput):
        generate([get_task("libero_goal", 1)], [25], root=tmp_path)
    assert not list(tmp_path.rglob("*.npz"))


def test_nothing_is_submitted_when_every_episode_exists(tmp_path):
    class Refusing:
        def map(self, fn, items, ordered=False):  # noqa: ARG002 (the executor's interface)
            assert list(items) == [], "an item was submitted for episodes that exist"
            return iter(())

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return None

    key = DemoKey("libero_goal", 1, 0, "clean")
    key.path(tmp_path).parent.mkdir(parents=True)
    np.savez_compressed(key.path(tmp_path), meta=np.array("{}"))
    assert generate([get_task("libero_goal", 1)], [0], variants=("clean",), executor=Refusing(), root=tmp_path) == 0


@pytest.mark.sim
def test_a_pool_worker_records_the_same_episode_as_this_process(tmp_path):
    task = get_task("libero_goal", 1)
    serial, pooled = tmp_path / "serial", tmp_path / "pooled"
    assert generate([task], [0], variants=("clean",), root=serial) == 1
    with PoolExecutor(1) as pool:
        assert generate([task], [0], variants=("clean",), executor=pool, root=pooled) == 1
    key = DemoKey("libero_goal", 1, 0, "clean")
    with np.load(key.path(serial)) as a, np.load(key.path(pooled)) as b:
        assert set(a.files) == set(b.files)
        for name in a.files:
            if name != "meta":  # the meta holds the wall time
                np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_an_episode_recorded_with_an_older_motion_of_a_skill_it_used_is_recorded_again(tmp_path, monkeypatch):
    # A fixed expert must not leave its old episodes in the training set, and must not cost the
    # episodes of skills it did not touch.
    import json

    from lab.expert import expert
    from lab.train.libero_demos import is_current, missing

    def write(key: DemoKey, skills: list[str], motion: dict[str, int] | None) -> None:
        meta = {"plan": [{"skill": s} for s in skills], **({"motion": motion} if motion is not None else {})}
        key.path(tmp_path).parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(key.path(tmp_path), meta=np.array(json.dumps(meta)))

    monkeypatch.setattr(expert, "MOTION_REVISIONS", {"close": 2})
    monkeypatch.setattr("lab.train.libero_demos.MOTION_REVISIONS", expert.MOTION_REVISIONS)
    closing, placing = DemoKey("libero_goal", 1, 0, "clean"), DemoKey("libero_goal", 1, 3, "clean")
    write(closing, ["pick_place_in", "close"], {"close": 2, "pick_place_in": 1})
    write(placing, ["pick_place_on"], None)  # recorded before revisions were stored: revision 1
    assert is_current(closing.path(tmp_path)) and is_current(placing.path(tmp_path))
    monkeypatch.setitem(expert.MOTION_REVISIONS, "close", 3)
    assert not is_current(closing.path(tmp_path)) and is_current(placing.path(tmp_path))
    assert missing([get_task("libero_goal", 1)], [0, 3], variants=("clean",), root=tmp_path) == 1
    assert not is_current(tmp_path / "absent.npz")


def test_the_report_counts_successes_and_those_within_the_suites_step_cap(tmp_path, monkeypatch):
    import json

    from lab.train import libero_demos

    monkeypatch.setattr(libero_demos, "demo_root", lambda: tmp_path)
    for state, (ok, steps) in enumerate([(True, 120), (True, 340), (False, 600)]):
        key = DemoKey("libero_goal", 3, state, "clean")
        key.path(tmp_path).parent.mkdir(parents=True, exist_ok=True)
        meta = {"task": "open_the_top_drawer", "success": ok, "steps": steps, "plan": [], "motion": {}, "wall_s": 2.0}
        np.savez_compressed(key.path(tmp_path), meta=np.array(json.dumps(meta)))
    (row,) = libero_demos.report()
    assert (row["suite"], row["task"], row["episodes"], row["success"]) == ("libero_goal", 3, 3, 2)
    assert row["cap"] == 300 and row["within_cap"] == 1 and row["median_steps"] == 230 and row["stale"] == 0
