"""The input-quality and visual-context tools against a real SQLite memory (kinematic fake session):
the camera's nominal frames in memory are the reference, like is compared with like."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.params import ParamStore
from memory_store.records import NodeRecord, TrajectoryRecord
from tools.context import ToolContext
from tools.understanding import references as rf
from tools.understanding import tools as ut

INSTR = "put the cube on the plate"


@pytest.fixture()
def services(tmp_path: Path):
    from memory_store.db import MemoryStore
    from memory_store.encoders import SceneCNNEncoder, shared_text_encoder
    from sim.fake import SUITE, FakeBackend
    from tools.sessions import SessionManager

    rf.clear_caches()
    store = MemoryStore(tmp_path / "memory.db", shared_text_encoder(), SceneCNNEncoder())
    sessions = SessionManager(max_sessions=3)
    sessions.register_backend(SUITE, FakeBackend())
    params = ParamStore(tmp_path / "params.json")
    ctx = ToolContext({"memory": lambda: store, "sessions": lambda: sessions, "params": lambda: params})
    yield ctx, sessions, store
    sessions.close_all()
    store.close()
    rf.clear_caches()


def _frames(sessions, sid: str, n: int, size: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(robot state, agentview frame) at n points of a short arm motion."""
    live = sessions.get(sid)
    out = []
    for i in range(n):
        o = live.sim.step(np.array([0.3 * np.sin(i), 0.3 * np.cos(i), 0.0, 0, 0, 0, -1.0]))
        out.append((o.robot_state, live.sim.observe(("agentview",), size=size).images["agentview"]))
    return out


def _store(store, policy: str, frames, context: dict, gain: float = 1.0) -> None:
    nodes = [NodeRecord(INSTR, s, (img.astype(float) * gain).clip(0, 255).astype(np.uint8), 0.05 * i)
             for i, (s, img) in enumerate(frames)]
    store.add_trajectory(TrajectoryRecord(policy, INSTR, "pick_place", nodes, True, context))


def test_input_quality_compares_with_the_scenes_nominal_frames_in_memory(services) -> None:
    ctx, sessions, store = services
    sid = sessions.create("fake", 0, seed=0).session_id
    live = sessions.get(sid)
    here = {"suite": live.task.suite, "scene": live.task.name, "perturbation": "none"}
    before = ut.check_input_quality.handler(ut.InputQualityInput(session_id=sid), ctx)
    assert before.reference == "none" and "reference" not in before.components
    # Memory of this camera under other light (30 % brighter), and of another scene: only the
    # nominal frames of this scene are the reference, and against them the frame is off.
    _store(store, "vla", _frames(sessions, sid, 6, 64), {**here, "perturbation": "lighting"})
    _store(store, "vla", _frames(sessions, sid, 6, 64), {**here, "scene": "elsewhere"})
    none_yet = ut.check_input_quality.handler(ut.InputQualityInput(session_id=sid), ctx)
    assert none_yet.reference == "none"
    _store(store, "vla", _frames(sessions, sid, 6, 64), here, gain=1.3)
    darker = ut.check_input_quality.handler(ut.InputQualityInput(session_id=sid), ctx)
    assert darker.reference.startswith("memory: 6 nominal frames of ") and "(1 trajectories)" in darker.reference
    assert darker.raw["z_log_mean_green"] < -3 and darker.components["reference"] < 0.2
    assert darker.weights["reference"] == ctx.service("params").get("understanding.quality.w_reference")
    _store(store, "vla", _frames(sessions, sid, 6, 64), here)  # now also frames like the current one
    rf.clear_caches()
    mixed = ut.check_input_quality.handler(ut.InputQualityInput(session_id=sid), ctx)
    assert mixed.raw["reference_frames"] == 12 and mixed.score > darker.score
    # The wrist camera has no frames in memory: absolute metrics only.
    wrist = ut.check_input_quality.handler(ut.InputQualityInput(session_id=sid, camera="wrist"), ctx)
    assert wrist.reference == "none"


def test_visual_context_tells_the_remembered_viewpoint_from_a_moved_one(services) -> None:
    ctx, sessions, store = services
    sid = sessions.create("fake", 0, seed=0).session_id
    frames = _frames(sessions, sid, 4, 64)
    _store(store, "same_view", frames, {"scene": "fake"})
    moved = [(s, np.roll(img, (7, -5), axis=(0, 1))) for s, img in frames]  # the camera moved
    _store(store, "moved_view", moved, {"scene": "fake"})
    again = sessions.create("fake", 0, seed=0).session_id
    _frames(sessions, again, 4, 64)  # the same motion: now where the last remembered frame was taken
    r = ut.check_visual_context.handler(ut.VisualContextInput(session_id=again, top_k=1), ctx)
    by = {p.policy: p for p in r.per_policy}
    assert r.per_policy[0].policy == "same_view" and by["same_view"].score > 0.99  # rendered at memory's size
    assert by["moved_view"].score < by["same_view"].score - 0.1
    assert by["same_view"].evidence[0]["node_id"] == str(int(store.node_cache.node_id[3]))
    params = ctx.service("params")
    while params.get("understanding.visual.w_layout") > 0:  # CNN only: the moved view looks nearly the same
        params.move("understanding.visual.w_layout", "decrease", reason="test: CNN only")
    cnn_only = {p.policy: p.score for p in
                ut.check_visual_context.handler(ut.VisualContextInput(session_id=again, top_k=1), ctx).per_policy}
    assert cnn_only["same_view"] - cnn_only["moved_view"] < by["same_view"].score - by["moved_view"].score


def test_visual_context_on_an_empty_memory_is_a_state_error_not_bad_input(services) -> None:
    from core.errors import InvalidState

    ctx, sessions, _ = services
    sid = sessions.create("fake", 0, seed=0).session_id
    with pytest.raises(InvalidState, match="memory holds no policy executions"):
        ut.check_visual_context.handler(ut.VisualContextInput(session_id=sid), ctx)
