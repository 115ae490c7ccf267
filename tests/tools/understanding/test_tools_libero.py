"""The input-quality and visual-context tools on real LIBERO frames: memory holds nominal rollouts of
the scene; a re-lit scene and a moved camera are flagged, the nominal scene is not."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.params import ParamStore
from memory_store.records import NodeRecord, TrajectoryRecord
from sim.types import Perturbation
from tools.context import ToolContext
from tools.understanding import references as rf
from tools.understanding import tools as ut

SUITE, TASK = "libero_goal", "put_the_bowl_on_the_plate"
INSTR = "put the bowl on the plate"


@pytest.mark.slow
@pytest.mark.sim
def test_relit_scene_and_moved_camera_are_flagged_against_nominal_memory(tmp_path: Path) -> None:
    from memory_store.db import MemoryStore
    from memory_store.encoders import SceneCNNEncoder, shared_text_encoder
    from policies.recording import IMAGE_SIZE
    from tools.sessions import SessionManager

    rf.clear_caches()
    store = MemoryStore(tmp_path / "memory.db", shared_text_encoder(), SceneCNNEncoder())
    sessions = SessionManager(max_sessions=1)
    params = ParamStore(tmp_path / "params.json")
    ctx = ToolContext({"memory": lambda: store, "sessions": lambda: sessions, "params": lambda: params})
    try:
        sid = sessions.create(SUITE, TASK, seed=5, init_state=5).session_id
        sim = sessions.get(sid).sim
        rng = np.random.default_rng(0)
        for init in range(5, 10):  # nominal rollouts of the scene, as run_policy records them
            sim.set_perturbation(None)
            obs = sim.reset(seed=init, init_state=init)
            nodes, action = [], np.zeros(7)
            for step in range(12):
                if step % 3 == 0:
                    img = sim.observe(("agentview",), size=IMAGE_SIZE).images["agentview"]
                    nodes.append(NodeRecord(INSTR, obs.robot_state, img, 0.05 * step))
                action = 0.8 * action + 0.2 * rng.uniform(-1, 1, 7)
                action[6] = -1.0
                obs = sim.step(action)
            store.add_trajectory(TrajectoryRecord("bc_pickplace", INSTR, "pick_place", nodes, True,
                                                  {"suite": SUITE, "scene": TASK, "perturbation": "none"}))
        out = {}
        for name, pert in (("nominal", None), ("lighting", Perturbation("lighting", 0.5)),
                           ("camera", Perturbation("camera", 0.5))):
            sim.set_perturbation(pert)
            sim.reset(seed=0, init_state=0)
            out[name] = (ut.check_input_quality.handler(ut.InputQualityInput(session_id=sid), ctx),
                         ut.check_visual_context.handler(ut.VisualContextInput(session_id=sid), ctx).per_policy[0])
        sim.set_perturbation(None)
    finally:
        sessions.close_all()
        store.close()
        rf.clear_caches()
    q_nom, v_nom = out["nominal"]
    assert q_nom.reference.startswith(f"memory: 20 nominal frames of {SUITE}/{TASK}")
    assert q_nom.verdict == "ok" and v_nom.verdict == "in_distribution" and v_nom.n_reference == 20
    assert out["lighting"][0].verdict == "poor" and out["lighting"][0].score < q_nom.score - 0.2
    assert out["camera"][1].verdict == "unfamiliar" and out["camera"][1].score < v_nom.score - 0.1
