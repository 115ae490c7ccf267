"""The privileged expert's pick-and-place in roboharness_lh scenes (the demonstrations bc_pickplace
clones there). Each needs its own lh env (seconds and ~2 GB), so these are slow tests."""

from __future__ import annotations

import pytest

from lab.expert.expert import PrivilegedExpert
from lab.expert.grasps import carry_height
from lab.expert.scene import SceneTruth
from policies.runner import run_policy
from sim.subtasks import Subtask


@pytest.fixture(scope="module")
def lh06():  # type: ignore[no-untyped-def]
    from sim.libero_setup import ensure_libero

    ensure_libero()
    from sim.session import create_session
    from sim.suites import get_task

    session = create_session(get_task("roboharness_lh", "lh06_open_drawer_retrieve"), seed=500)
    yield session
    session.close()


@pytest.mark.slow
@pytest.mark.sim
def test_a_bowl_in_the_open_drawer_is_carried_above_the_drawer_walls(lh06) -> None:  # type: ignore[no-untyped-def]
    lh06.reset(seed=500)
    truth = SceneTruth(lh06.ground_truth())
    lo, _ = truth.object_box("akita_black_bowl_1")
    assert lo[2] > 1.0  # it starts in the top drawer, not on the table
    # The drawer's walls reach ~1.12 m: the default 1.15 m transport would drag the bowl over them.
    assert carry_height(truth, "akita_black_bowl_1", float(lo[2]) + 0.04, 1.15) > 1.17


@pytest.mark.slow
@pytest.mark.sim
def test_expert_takes_the_bowl_out_of_the_open_drawer_onto_the_plate(lh06) -> None:  # type: ignore[no-untyped-def]
    subtask = Subtask("pick_place_on", "akita_black_bowl_1", "plate_1")
    lh06.reset(seed=500)
    assert not lh06.evaluate([subtask.predicate])[0].satisfied
    rollout = run_policy(lh06, PrivilegedExpert(lh06), subtask, max_steps=400, record=False)
    assert rollout.success, (rollout.message, rollout.policy_log)
