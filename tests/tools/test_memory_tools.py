"""The memory tools over a real MemoryStore (real SQLite, MiniLM, CNN) and the fake simulator."""

from __future__ import annotations

import numpy as np
import pytest

from memory_store.records import NodeRecord, TrajectoryRecord
from tools.catalog import build_registry
from tools.context import ToolContext


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    from memory_store.db import MemoryStore
    from memory_store.encoders import SceneCNNEncoder, shared_text_encoder
    from sim.fake import SUITE, FakeBackend
    from tools.resources import ResourceStore
    from tools.sessions import SessionManager

    root = tmp_path_factory.mktemp("memory_tools")
    store = MemoryStore(root / "memory.sqlite", shared_text_encoder(), SceneCNNEncoder())
    sessions = SessionManager(max_sessions=2)
    sessions.register_backend(SUITE, FakeBackend())
    resources = ResourceStore(root / "resources")
    sid = sessions.create("fake", 0, seed=0).session_id
    with sessions.use(sid) as live:
        frame = live.sim.observe(("agentview",)).images["agentview"]
    rng = np.random.default_rng(0)
    for policy, success in (("tamp", True), ("tamp", False), ("vla", True)):
        nodes = [NodeRecord("put the cube on the plate", rng.normal(size=16),
                            (frame * (1 - 0.05 * i)).astype(np.uint8), 0.05 * i) for i in range(8)]
        store.add_trajectory(TrajectoryRecord(policy, "put the cube on the plate", "pick_place", nodes, success,
                                              {"scene": "fake", "objects": ["cube_1", "plate_1"]}, duration_s=0.4))
    ctx = ToolContext({"memory": lambda: store, "sessions": lambda: sessions, "resources": lambda: resources})
    yield build_registry(("tools.memory_tools",)), ctx, resources
    sessions.close_all()
    store.close()


def _call(reg, ctx, name, **args):
    t = reg.get(name)
    return t.handler(reg.validate(name, args), ctx)


def test_retrieve_memory_uses_the_session_frame_and_returns_image_links(env):
    reg, ctx, resources = env
    sid = ctx.service("sessions").live_ids()[0]
    res = _call(reg, ctx, "retrieve_memory", instruction="place the cube onto the plate", session_id=sid,
                k_vis=3, with_images=True)
    assert res.used_observation and res.searched_nodes == 24
    assert [h.policy for h in res.hits] and all(h.success for h in res.hits)
    best = res.hits[0]
    assert best.step_index == 0 and best.visual_score == pytest.approx(1.0, abs=1e-4)  # the identical frame
    data, mime = resources.read(best.image.uri)
    assert mime == "image/png" and data[:4] == b"\x89PNG"


def test_retrieve_memory_restricted_to_one_bank(env):
    reg, ctx, _ = env
    res = _call(reg, ctx, "retrieve_memory", instruction="put the cube on the plate", policy="vla", k_vis=20)
    assert {h.policy for h in res.hits} == {"vla"} and len(res.hits) == 8 and not res.used_observation


def test_trajectory_window_returns_neighbours_around_the_node(env):
    reg, ctx, _ = env
    hit = _call(reg, ctx, "retrieve_memory", instruction="put the cube on the plate", k_vis=1).hits[0]
    _, nodes = ctx.service("memory").get_trajectory(hit.trajectory_id)
    res = _call(reg, ctx, "get_trajectory_window", node_id=nodes[4].id, window=2)
    assert [n.step_index for n in res.nodes] == [2, 3, 4, 5, 6] and res.center_index == 2
    assert res.trajectory_length == 8 and res.context["scene"] == "fake"


def test_policy_statistics_reports_beta_posterior_per_policy(env):
    reg, ctx, _ = env
    rows = {r.group["policy"]: r for r in _call(reg, ctx, "policy_statistics").rows}
    assert (rows["tamp"].successes, rows["tamp"].failures) == (1, 1)
    assert rows["tamp"].success_rate_posterior_mean == pytest.approx(0.5)
    assert rows["vla"].success_rate_posterior_mean == pytest.approx(2 / 3)
    assert rows["vla"].ci95_low < 2 / 3 < rows["vla"].ci95_high


def test_bad_arguments_are_field_level_errors(env):
    from core.errors import InvalidInput

    reg, ctx, _ = env
    with pytest.raises(InvalidInput, match="k_vis"):
        reg.validate("retrieve_memory", {"instruction": "x", "k_vis": 0})
    with pytest.raises(InvalidInput, match="statistics column"):
        _call(reg, ctx, "policy_statistics", group_by=["colour"])
