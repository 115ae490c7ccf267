"""Tool-level tests of the bridge and understanding tools over real services: a real SQLite memory
store (real MiniLM text encoder), the kinematic fake session backend and a real parameter store."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.errors import NoAdmissibleTarget, UnknownPolicy, UnknownSession
from core.params import ParamStore
from lab.bench.synthetic_banks import make_bank
from memory_store.records import NodeRecord, TrajectoryRecord
from tools.context import ToolContext

INSTR = "put the cube on the plate"


def _fake_like(states: np.ndarray) -> np.ndarray:
    """Synthetic demo states re-expressed in the fake arm's frame (it reports zero joints and a fixed
    orientation), so the fake can actually reach them."""
    s = states.copy()
    s[:, 10:14] = (1.0, 0.0, 0.0, 0.0)
    s[:, 14], s[:, 15] = 0.04, -0.04
    return s


@pytest.fixture(scope="module")
def services(tmp_path_factory: pytest.TempPathFactory):
    from memory_store.db import MemoryStore
    from memory_store.encoders import SceneCNNEncoder, shared_text_encoder
    from sim.fake import SUITE, FakeBackend
    from tools.sessions import SessionManager

    root: Path = tmp_path_factory.mktemp("bridge_tools")
    store = MemoryStore(root / "memory.db", shared_text_encoder(), SceneCNNEncoder())
    bank = make_bank(n_traj=8, length=40, seed=0)
    for states in bank.trajectories:
        nodes = [NodeRecord(INSTR, s, None, 0.05 * i) for i, s in enumerate(_fake_like(states))]
        store.add_trajectory(TrajectoryRecord("vla", INSTR, "pick_place", nodes, True, {"scene": "fake"}))
    # A policy whose memory states are all outside the Panda's joint limits: nothing is reachable.
    bad = _fake_like(bank.trajectories[0])
    bad[:, 3] = 0.5
    store.add_trajectory(TrajectoryRecord("broken", INSTR, "pick_place",
                                          [NodeRecord(INSTR, s, None, 0.05 * i) for i, s in enumerate(bad)], True))
    sessions = SessionManager(max_sessions=4)
    sessions.register_backend(SUITE, FakeBackend())
    params = ParamStore(root / "params.json")
    ctx = ToolContext({"memory": lambda: store, "sessions": lambda: sessions, "params": lambda: params})
    yield ctx, sessions, store
    sessions.close_all()
    store.close()


def _session(sessions) -> str:
    return sessions.create("fake", 0, seed=0).session_id


def _with_kinematics(sessions, sid: str) -> None:
    """The fake arm has no joints; give it a lookup 'IK' (joints of the demonstration state whose grip
    site is nearest), and start it 20 cm to the side of where the demonstrations went."""
    live = sessions.get(sid)
    orig = live.sim._robot_state
    demo = np.concatenate(make_bank(n_traj=8, length=40, seed=0).trajectories)

    def robot_state() -> np.ndarray:
        s = orig()
        s[:7] = demo[int(np.argmin(np.linalg.norm(demo[:, 7:10] - s[7:10], axis=1))), :7]
        return s

    live.sim._robot_state = robot_state
    live.sim._eef = live.sim._eef + np.array([0.0, 0.2, 0.0])


def test_build_and_execute_bridge_moves_fake_robot_into_support_and_stores_handoff(services) -> None:
    from tools.bridge_tools import (
        BuildBridgeInput,
        ExecuteBridgeInput,
        ScoreStateInput,
        build_bridge_tool,
        execute_bridge_tool,
        score_state_tool,
    )

    ctx, sessions, store = services
    sid = _session(sessions)
    _with_kinematics(sessions, sid)
    before = score_state_tool.handler(ScoreStateInput(session_id=sid, policy="vla", instruction=INSTR,
                                                      use_image=False), ctx)
    plan = build_bridge_tool.handler(BuildBridgeInput(session_id=sid, policy="vla", instruction=INSTR,
                                                      use_image=False), ctx)
    assert not before.compatible and before.support_distance > before.threshold
    assert plan.support_distance <= plan.epsilon and plan.target_score >= 0
    assert plan.current_support_distance == pytest.approx(before.support_distance)
    assert len(plan.anchors) == ctx.service("params").get("bridge.k_vis")
    progress: list[float] = []
    child = ctx.child(lambda done, total, msg: progress.append(done), None)
    done = execute_bridge_tool.handler(ExecuteBridgeInput(session_id=sid, bridge_id=plan.bridge_id), child)
    assert done.reached and done.position_error < 0.02 and progress
    assert not done.posture_controlled and done.joint_error >= 0  # the fake has no OSC controller behind it
    assert isinstance(plan.kinematic_candidates, bool)
    after = score_state_tool.handler(ScoreStateInput(session_id=sid, policy="vla", instruction=INSTR,
                                                     use_image=False), ctx)
    # The fake has no inverse kinematics (its joints are a nearest-demonstration lookup), so only the
    # end-effector part of the mismatch is closed here; the LIBERO test checks the full state.
    print("support before/after", before.support_distance, after.support_distance, done.final_support_distance)
    assert after.support_distance < before.support_distance
    traj, nodes = store.get_trajectory(done.trajectory_id)
    assert traj.is_bridge and traj.policy == "memory_bridge" and len(nodes) == done.steps + 1


def test_bridge_errors_are_specific(services) -> None:
    from tools.bridge_tools import (
        BuildBridgeInput,
        ExecuteBridgeInput,
        build_bridge_tool,
        execute_bridge_tool,
    )

    ctx, sessions, _ = services
    sid = _session(sessions)
    with pytest.raises(UnknownPolicy, match="did you mean 'vla'"):
        build_bridge_tool.handler(BuildBridgeInput(session_id=sid, policy="vlaa", instruction=INSTR,
                                                   use_image=False), ctx)
    with pytest.raises(NoAdmissibleTarget, match="joint_limits"):
        build_bridge_tool.handler(BuildBridgeInput(session_id=sid, policy="broken", instruction=INSTR,
                                                   use_image=False), ctx)
    with pytest.raises(UnknownSession):
        build_bridge_tool.handler(BuildBridgeInput(session_id="nope", policy="vla", instruction=INSTR,
                                                   use_image=False), ctx)
    from core.errors import NotFound

    with pytest.raises(NotFound, match="bridge"):
        execute_bridge_tool.handler(ExecuteBridgeInput(session_id=sid, bridge_id="br-missing"), ctx)


def test_visual_context_and_state_compatibility_tools(services) -> None:
    from tools.understanding import tools as ut

    ctx, sessions, store = services
    sid = _session(sessions)
    live = sessions.get(sid)
    frames = [live.sim.observe(("agentview",)) for _ in range(3)]
    store.add_trajectory(TrajectoryRecord("camera_policy", INSTR, "pick_place",
                                          [NodeRecord(INSTR, f.robot_state, f.images["agentview"], 0.05 * i)
                                           for i, f in enumerate(frames)], True))
    vis = ut.check_visual_context.handler(ut.VisualContextInput(session_id=sid), ctx)
    by = {p.policy: p for p in vis.per_policy}
    assert vis.per_policy[0].policy == "camera_policy" and by["camera_policy"].score > 0.99
    assert by["camera_policy"].verdict == "in_distribution" and by["camera_policy"].evidence
    assert by["vla"].n_reference == 0 and by["vla"].verdict == "unfamiliar"
    with pytest.raises(UnknownPolicy):
        ut.check_visual_context.handler(ut.VisualContextInput(session_id=sid, policies=["ghost"]), ctx)
    comp = ut.check_state_compatibility.handler(
        ut.CompatibilityInput(session_id=sid, instruction=INSTR, policies=["vla", "broken"]), ctx)
    assert {p.policy for p in comp.per_policy} == {"vla", "broken"}
    assert all(p.support_distance >= 0 and p.threshold > 0 for p in comp.per_policy)
