"""Session tool handlers called directly with a ToolContext (no transport), over the fake suite."""

from __future__ import annotations

import base64

import pytest

from core.errors import Cancelled
from server.services import build_context
from server.settings import Settings
from tools.catalog import build_registry


@pytest.fixture
def run(tmp_path):
    ctx = build_context(Settings(fake_sim=True, resources_dir=tmp_path / "res"))
    reg = build_registry(("tools.session_tools",), evaluation=True)

    def call(name, args, context=None):
        return reg.get(name).handler(reg.validate(name, args), context or ctx)

    yield call
    ctx.service("sessions").close_all()


def test_episode_round_trip(run):
    suites = run("list_suites", {}).suites
    assert "fake" in [s.name for s in suites]
    tasks = run("list_tasks", {"suite": "fake"})
    assert tasks.total == 2 and tasks.tasks[0].instruction == "put the cube on the plate"
    s = run("start_session", {"suite": "fake", "task": 0, "seed": 5,
                              "perturbation": {"category": "language", "severity": 0.5}})
    assert s.instruction.startswith("please") and s.objects == ["cube_1", "plate_1"]
    obs = run("get_observation", {"session_id": s.session_id, "cameras": ["agentview", "wrist"]})
    assert len(obs.robot_state.joint_pos) == 7 and len(obs.robot_state.eef_pos) == 3
    assert [i.camera for i in obs.images] == ["agentview", "wrist"]
    assert obs.images[1].resource.uri.endswith("/frames/2.png")
    assert len(base64.b64decode(obs.images[0].preview_png_base64)) < 4096
    goal = run("get_goal_status", {"session_id": s.session_id})
    assert goal.success is False and goal.progress == 0.0 and goal.n_stages == 1
    held = run("hold_position", {"session_id": s.session_id, "steps": 3})
    assert held.steps_taken == 3 and held.step == 3
    end = run("end_session", {"session_id": s.session_id})
    assert end.steps == 3 and end.frames_stored == 2


def test_hold_position_honours_cancellation_and_reports_progress(run, tmp_path):
    ctx = build_context(Settings(fake_sim=True, resources_dir=tmp_path / "res2"))
    sid = run("start_session", {"suite": "fake", "task": 1}, ctx).session_id
    seen = []
    child = ctx.child(lambda d, t, m: seen.append(d), lambda: len(seen) >= 2)
    with pytest.raises(Cancelled):
        run("hold_position", {"session_id": sid, "steps": 100}, child)
    assert seen == [5, 10]
    assert run("get_goal_status", {"session_id": sid}, ctx).step == 10  # the lock was released
    ctx.service("sessions").close_all()
