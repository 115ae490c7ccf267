"""The Memory Bridge in a real LIBERO session: memory from recorded rollouts, a displaced arm,
a bridge back toward the next policy's region, and the next policy run from there."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = [pytest.mark.slow, pytest.mark.sim]

INSTR = "put the bowl on the plate"


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory):
    from lab.expert.expert import PrivilegedExpert
    from memory_store.db import MemoryStore
    from memory_store.encoders import SceneCNNEncoder, shared_text_encoder
    from policies.runner import run_policy
    from sim.session import create_session
    from sim.subtasks import Subtask
    from sim.suites import get_task

    session = create_session(get_task("libero_goal", "put_the_bowl_on_the_plate"), seed=0, init_state=0)
    store = MemoryStore(tmp_path_factory.mktemp("bridge_libero") / "m.db", shared_text_encoder(), SceneCNNEncoder())
    subtask = Subtask("pick_place_on", "akita_black_bowl_1", "plate_1", INSTR)
    for i in range(3):  # the next policy's memory bank: its successful rollouts from LIBERO's starts
        session.reset(seed=i, init_state=i)
        r = run_policy(session, PrivilegedExpert(session), subtask, 300, record_images_every=5)
        assert r.success
        store.add_trajectory(r.trajectory)
    yield session, store, subtask
    session.close()
    store.close()


def test_bridge_moves_a_displaced_arm_toward_the_next_policys_region(world) -> None:
    from bridge.anchors import anchors_from_store
    from bridge.execution import execute_plan
    from bridge.targets import BridgeConfig, build_distribution, score_state, select_target
    from lab.expert.expert import PrivilegedExpert
    from policies.runner import run_policy

    session, store, subtask = world
    session.reset(seed=10, init_state=10)
    for _ in range(25):  # a previous policy left the arm up and off to the side
        obs = session.step(np.array([0.0, 0.6, 0.4, 0.0, 0.0, 0.0, -1.0]))
    image = session.observe(("agentview",)).images["agentview"]
    cfg = BridgeConfig()
    anchors = anchors_from_store(store, "privileged_expert", INSTR, image, k_text=64, k_vis=8, l=cfg.l)
    dist = build_distribution(anchors, cfg)
    before = score_state(dist, obs.robot_state)
    assert before.verdict == "out_of_distribution"
    plan = select_target(dist, obs.robot_state, cfg)
    assert plan.support_distance <= cfg.epsilon and plan.target_score >= 0
    done = execute_plan(session, plan, instruction=INSTR, to_policy="privileged_expert")
    after = score_state(dist, done.final_state)
    assert done.reached and done.record.is_bridge and len(done.record.nodes) == done.steps + 1
    # The eef servo closes the pose gap; the joints follow the controller's null space, so the full
    # 16-d distance lands near ε rather than at 0.
    assert after.support_distance < 0.5 * before.support_distance
    assert after.support_distance < 1.5 * cfg.epsilon
    store.add_trajectory(done.record)
    assert run_policy(session, PrivilegedExpert(session), subtask, 300).success
