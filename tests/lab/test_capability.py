"""The capability matrix's machinery on the kinematic fake scene: cells counted from the simulator's
predicate, refusals and unavailability told apart, starts from another policy's terminal state,
Wilson intervals, and a resumable cells file (a rerun measures nothing twice; a changed policy is
measured again). The LIBERO matrix itself is `roboharness bench capability`."""

from __future__ import annotations

import json
import socket
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from core.errors import OutOfCompetence
from core.stats import wilson
from lab.capability import matrix as cap
from policies import registry
from policies.port import Policy
from policies.remote import RemotePolicy
from sim.fake import FakeSession, get_task
from sim.subtasks import Subtask
from sim.types import Observation, Perturbation

CUBE = Subtask("pick_place_on", "cube_1", "plate_1", "put the cube on the plate")
CELL = cap.Cell("pick_place_known", "cube_on_plate", CUBE, prior=CUBE, max_steps=200)
CALLS: dict[str, int] = {}
PANDA_HOME = np.array([0.0, 0.18, 0.0, -2.44, 0.0, 2.62, 0.79])  # LIBERO's default arm configuration


class PerturbableFake(FakeSession):
    """The fake scene with the one session method the matrix needs beyond the port."""

    def set_perturbation(self, perturbation: Perturbation | None) -> None:
        self.perturbation = perturbation

    def _robot_state(self) -> np.ndarray:
        s = super()._robot_state()
        s[0:7] = PANDA_HOME  # joints where the safety filter's joint-limit check lets the hand move
        return s


class Mover(Policy):
    """A real (small) pick-and-place controller over perceived poses: above the cube, down, close,
    up, above the plate, down, open. It succeeds or fails by the fake's physics."""

    name = "mover"

    def __init__(self) -> None:
        self.plan: list[tuple[np.ndarray | None, float]] = []

    def check(self, subtask: Subtask, obs: Observation) -> None:
        if subtask.obj not in obs.perception:
            raise OutOfCompetence(f"{subtask.obj!r} is not perceived")

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        CALLS["mover"] = CALLS.get("mover", 0) + 1
        cube = obs.perception[subtask.obj].position
        plate = obs.perception[subtask.target].position
        up = np.array([0.0, 0.0, 0.12])
        self.plan = [(cube + up, -1), (cube, -1), (None, 1), (cube + up, 1), (plate + up, 1),
                     (plate + np.array([0, 0, 0.03]), 1), (None, -1), (plate + up, -1)]

    def act(self, obs: Observation) -> np.ndarray | None:
        while self.plan:
            goal, grip = self.plan[0]
            if goal is None:
                self.plan.pop(0)
                return np.array([0, 0, 0, 0, 0, 0, grip], float)
            err = goal - obs.robot_state[7:10]
            if np.linalg.norm(err) < 0.004:
                self.plan.pop(0)
                continue
            return np.concatenate([np.clip(err * 40.0, -1, 1), [0, 0, 0, grip]])
        return None


class Refuser(Policy):
    """Knows no object at all: refuses before acting."""

    name = "refuser"

    def check(self, subtask: Subtask, obs: Observation) -> None:
        raise OutOfCompetence(f"no model of {subtask.obj}")

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        raise AssertionError("a refusing policy is never reset")

    def act(self, obs: Observation) -> np.ndarray | None:
        return None


def _dead_remote() -> RemotePolicy:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        url = f"ws://127.0.0.1:{s.getsockname()[1]}"
    return RemotePolicy(url, execute_steps=5, image_size=64, connect_timeout_s=2.0, name="remote_down")


@pytest.fixture()
def fake_policies() -> Iterator[None]:
    CALLS.clear()
    registry.register("mover", Mover, replace=True)
    registry.register("refuser", Refuser, replace=True)
    registry.register("remote_down", _dead_remote, replace=True)
    yield
    for name in ("mover", "refuser", "remote_down"):
        registry.unregister(name)


def _run(plan: cap.Plan, path: Path) -> list[dict]:
    session = PerturbableFake(get_task("put_the_cube_on_the_plate"), seed=0, step_cost_s=0.0)
    try:
        return cap.matrix_rows(session, range(plan.seeds), plan, cap.Done(path), log=lambda m: None)
    finally:
        session.close()


def _row(rows: list[dict], policy: str, start: str = "default", perturbation: str = "nominal") -> dict:
    return next(r for r in rows if r["policy"] == policy and r["start"] == start and r["perturbation"] == perturbation)


def test_cells_count_successes_refusals_and_unavailability_apart(fake_policies, tmp_path: Path) -> None:
    plan = cap.Plan(("mover", "refuser", "remote_down"), (CELL,), starts=("default",), perturbations=("nominal",),
                    seeds=3)
    rows = _run(plan, tmp_path / "cells.jsonl")
    mover, refuser, remote = (_row(rows, p) for p in ("mover", "refuser", "remote_down"))
    assert (mover["successes"], mover["trials"]) == (3, 3) and mover["median_steps"] > 10
    assert (refuser["successes"], refuser["refused_before_acting"], refuser["unavailable"]) == (0, 3, 0)
    assert (remote["successes"], remote["refused_before_acting"], remote["unavailable"]) == (0, 0, 3)
    assert remote["failures"] == "unavailable:3" and refuser["failures"] == "out_of_competence:3"
    assert "no model of cube_1" in refuser["episodes"][0]["message"] and "message" not in mover["episodes"][0]
    lo, hi = wilson(3, 3)
    assert (mover["ci95_lo"], mover["ci95_hi"]) == (round(lo, 3), round(hi, 3))
    assert [e["init_state"] for e in mover["episodes"]] == [24, 23, 22]  # dev, held out from the demos (0-19)


def test_a_start_after_another_policy_begins_where_it_ended(fake_policies, tmp_path: Path) -> None:
    plan = cap.Plan(("mover", "refuser"), (CELL,), perturbations=("nominal",), seeds=2)
    assert plan.starts_for("mover") == ["default", "after:refuser"] and plan.size() == 4
    rows = _run(plan, tmp_path / "cells.jsonl")
    # The refuser never moves the robot: those seeds are the default start again and are not counted.
    after_refuser = _row(rows, "mover", "after:refuser")
    assert (after_refuser["trials"], after_refuser["prior_no_motion"]) == (0, 2)
    assert after_refuser["success_rate"] is None and (after_refuser["ci95_lo"], after_refuser["ci95_hi"]) == (0, 1)
    # After the mover put the cube on the plate (this test's prior is the cell's own subtask), the goal
    # already holds: nothing is asked of the refuser and those seeds are not counted.
    after_mover = _row(rows, "refuser", "after:mover")
    assert after_mover["prior_successes"] == 2 and after_mover["goal_already_held"] == 2
    assert after_mover["trials"] == 0 and after_mover["refused_before_acting"] == 0


def test_an_unreachable_remote_policy_costs_no_set_up_or_prior_rollout(fake_policies, tmp_path: Path) -> None:
    plan = cap.Plan(("mover", "remote_down"), (CELL,), perturbations=("nominal",), seeds=2)
    rows = _run(plan, tmp_path / "cells.jsonl")
    after_mover = _row(rows, "remote_down", "after:mover")
    assert CALLS["mover"] == 2  # its own default-start cell only: no prior run for the dead server's cell
    assert (after_mover["trials"], after_mover["unavailable"], after_mover["prior_successes"]) == (2, 2, 0)
    assert after_mover["failures"] == "unavailable:2"
    assert all("unreachable" in e["message"] for e in after_mover["episodes"])
    failed = _row(rows, "mover", "after:remote_down")  # the dead prior did not move: default start again
    assert failed["prior_no_motion"] == 2 and {e["prior_reason"] for e in failed["episodes"]} == {"unavailable"}


def test_a_rerun_skips_finished_cells_and_a_changed_policy_is_measured_again(
        fake_policies, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "cells.jsonl"
    plan = cap.Plan(("mover",), (CELL,), starts=("default",), perturbations=("nominal", "sensor_noise"), seeds=2)
    first = _run(plan, path)
    resets = CALLS["mover"]
    assert resets == 4 and len(path.read_text().splitlines()) == 2
    again = _run(plan, path)
    assert CALLS["mover"] == resets and [r["key"] for r in again] == [r["key"] for r in first]
    monkeypatch.setattr(cap, "fingerprint", lambda policy: "retrained")
    _run(plan, path)
    assert CALLS["mover"] == resets + 4 and len(path.read_text().splitlines()) == 4


def test_a_cut_off_last_line_only_repeats_that_cell(fake_policies, tmp_path: Path) -> None:
    path = tmp_path / "cells.jsonl"
    plan = cap.Plan(("mover",), (CELL,), starts=("default",), perturbations=("nominal", "layout"), seeds=1)
    _run(plan, path)
    lines = path.read_text().splitlines()
    path.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # killed mid-write
    CALLS.clear()
    _run(plan, path)
    assert CALLS["mover"] == 1 and json.loads(path.read_text().splitlines()[-1])["perturbation"] == "layout@0.5"


def test_the_report_has_the_table_intervals_and_a_full_run_estimate(fake_policies, tmp_path: Path) -> None:
    plan = cap.Plan(("mover", "refuser"), (CELL,), starts=("default",), perturbations=("nominal",), seeds=2)
    rows = _run(plan, tmp_path / "cells.jsonl")
    rep = cap.report(rows, plan, measured_now=2, wall_s=1.0, name="capability", done_path=tmp_path / "c.jsonl")
    f = rep.figures
    assert f["success_default_nominal"] == {"mover": {"pick_place_known": 1.0}, "refuser": {"pick_place_known": 0.0}}
    assert f["competent_skill_types_ge_0.8"] == {"mover": ["pick_place_known"], "refuser": []}
    assert f["full_matrix_cells"] == 2 * 2 * len(cap.CELLS) * 8 and f["full_matrix_estimate_hours"] is not None
    assert "| mover | pick_place_known | default | nominal | 2 | 2 |" in rep.table()


def test_the_language_perturbation_paraphrases_what_the_policy_is_told() -> None:
    told = cap._told(CUBE, "language", 0.9, seed=3)
    assert told.instruction != CUBE.instruction and (told.skill, told.obj, told.target) == ("pick_place_on",
                                                                                              "cube_1", "plate_1")
    assert cap._told(CUBE, "camera", 0.9, seed=3) is CUBE


def test_the_full_plan_covers_every_skill_type_and_perturbation() -> None:
    assert {c.skill_type for c in cap.CELLS} == {"pick_place_known", "pick_place_unknown", "open", "close",
                                                 "turn_on", "turn_off"}
    assert cap.PERTURBATIONS[0] == "nominal" and len(cap.PERTURBATIONS) == 8
    assert "capability" in __import__("lab.benchmarks", fromlist=["BENCHMARKS"]).BENCHMARKS


def test_report_only_reads_what_a_stopped_run_finished(fake_policies, tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "cells.jsonl"
    plan = cap.Plan(("mover",), (CELL,), starts=("default",), perturbations=("nominal", "camera"), seeds=1)
    _run(cap.Plan(("mover",), (CELL,), starts=("default",), perturbations=("nominal",), seeds=1), path)
    monkeypatch.setattr(cap, "fingerprint", lambda policy: "edited since")
    CALLS.clear()
    rep = cap._report_only(plan, "capability_slice", path)
    assert not CALLS and [r["perturbation"] for r in rep.figures["cells_detail"]] == ["nominal"]
    assert rep.figures["success_default_nominal"] == {"mover": {"pick_place_known": 1.0}}


def test_report_only_current_leaves_out_cells_of_an_edited_policy(fake_policies, tmp_path: Path,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "cells.jsonl"
    plan = cap.Plan(("mover", "refuser"), (CELL,), starts=("default",), perturbations=("nominal",), seeds=1)
    _run(plan, path)
    real = cap.fingerprint
    monkeypatch.setattr(cap, "fingerprint", lambda policy: "edited since" if policy == "mover" else real(policy))
    CALLS.clear()
    rep = cap._report_only(plan, "capability_slice", path, current=True)
    assert not CALLS and [r["policy"] for r in rep.figures["cells_detail"]] == ["refuser"]
    assert rep.figures["stale_cells_left_out"] == 1
    assert [r["policy"] for r in cap._report_only(plan, "x", path).figures["cells_detail"]] == ["mover", "refuser"]
