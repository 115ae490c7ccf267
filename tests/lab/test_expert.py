"""The privileged expert on real MuJoCo: one rollout per single skill, and its exclusion from the registry.

The ≥10-seed success sweep per skill is the benchmark (`roboharness bench policies`), not this file.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput, UnknownPolicy
from lab.expert.expert import PrivilegedExpert
from policies import registry
from policies.port import PolicyWrapper
from policies.runner import run_policy
from sim.subtasks import Subtask


@pytest.mark.sim
@pytest.mark.parametrize("subtask", [
    Subtask("pick_place_on", "akita_black_bowl_1", "plate_1", "put the bowl on the plate"),
    Subtask("open", "wooden_cabinet_1_middle_region", None, "open the middle drawer of the cabinet"),
    Subtask("turn_on", "flat_stove_1", None, "turn on the stove"),
], ids=lambda s: s.skill)
def test_expert_solves_single_skill_from_initial_state(fresh, subtask):
    assert not fresh.evaluate([subtask.predicate])[0].satisfied
    rollout = run_policy(fresh, PrivilegedExpert(fresh), subtask, max_steps=400, record=False)
    assert rollout.success, (rollout.message, rollout.policy_log)
    assert fresh.evaluate([subtask.predicate])[0].satisfied
    assert 40 < rollout.steps < 300


@pytest.mark.sim
def test_expert_closes_what_it_opened(fresh):
    open_ = Subtask("open", "wooden_cabinet_1_top_region")
    close = Subtask("close", "wooden_cabinet_1_top_region")
    assert run_policy(fresh, PrivilegedExpert(fresh), open_, 300, record=False).success
    assert not fresh.evaluate([close.predicate])[0].satisfied
    rollout = run_policy(fresh, PrivilegedExpert(fresh), close, 300, record=False)
    assert rollout.success, rollout.policy_log


@pytest.mark.sim
def test_expert_closes_a_wide_open_drawer_without_catching_its_front(fresh):
    # From LIBERO's default start the hand stands beside the open drawer's front: going straight to
    # the push start it caught the front's edge and pushed the drawer onto its open stop, for minutes.
    import numpy as np

    from lab.train.dataset import set_joints

    joint = "wooden_cabinet_1_top_level"
    set_joints(fresh, ((joint, -0.155, -0.155),), np.random.default_rng(0))
    expert = PrivilegedExpert(fresh)
    seen: list[float] = []

    class Watched(PolicyWrapper):
        def act(self, obs):  # type: ignore[no-untyped-def]
            gt = fresh.ground_truth()
            seen.append(float(gt["data"].qpos[gt["model"].joint(joint).qposadr[0]]))
            return self.inner.act(obs)

    rollout = run_policy(fresh, Watched(expert), Subtask("close", "wooden_cabinet_1_top_region"), 300, record=False)
    assert rollout.success, rollout.policy_log
    assert min(seen) > -0.158 and rollout.steps < 130, (min(seen), rollout.steps)


@pytest.mark.sim
def test_expert_closes_a_drawer_whose_front_is_a_few_centimetres_over_the_table():
    # The white cabinet's bottom drawer (LIBERO-90 KITCHEN_SCENE4): an upright hand stood on the table
    # above its handle and the forearm on the wine rack in front; the low hand closes it.
    from sim.session import create_session
    from sim.suites import get_task

    session = create_session(get_task("libero_90", 22), seed=0, init_state=1)
    try:
        close = Subtask("close", "white_cabinet_1_bottom_region")
        assert not session.evaluate([close.predicate])[0].satisfied
        rollout = run_policy(session, PrivilegedExpert(session), close, 300, record=False)
        assert rollout.success, rollout.policy_log
    finally:
        session.close()


def test_a_handle_is_taken_with_the_half_turn_of_the_hand_nearer_the_default_one():
    # The gripper is the same under a half turn about its pointing axis; the wrist's last joint is not.
    from scipy.spatial.transform import Rotation

    from policies import primitives as P

    home = Rotation.from_quat(P.top_down_quat(0.0)).inv()
    for heading in np.linspace(-np.pi, np.pi, 13):
        got = Rotation.from_quat(P.handle_quat(float(heading)))
        assert np.allclose(got.apply([0, 0, 1]), [np.cos(heading), np.sin(heading), 0], atol=1e-9)
        other = got * Rotation.from_euler("z", np.pi)
        assert (home * got).magnitude() <= (home * other).magnitude() + 1e-6
    assert np.allclose(P.handle_quat(-np.pi / 2), P.horizontal_quat(-np.pi / 2))  # libero_goal's cabinet


@pytest.mark.sim
def test_expert_refuses_objects_that_are_not_in_the_scene(fresh):
    rollout = run_policy(fresh, PrivilegedExpert(fresh), Subtask("pick_place_on", "ketchup_1", "plate_1"), 100)
    assert rollout.failure_reason == "out_of_competence" and rollout.steps == 0
    assert "ketchup_1" in rollout.message


def test_expert_is_not_an_agent_facing_policy():
    assert "privileged_expert" not in registry.list_policies()
    with pytest.raises(UnknownPolicy):
        registry.load_policy("privileged_expert")
    with pytest.raises(InvalidInput):
        registry.register("helpful", "lab.expert.expert:PrivilegedExpert")
    with pytest.raises(InvalidInput):
        registry.register("helpful", PrivilegedExpert)  # type: ignore[arg-type]
    assert "helpful" not in registry.list_policies()
