"""The understanding tools over the kinematic fake session, a real parameter store and the real cards."""

from __future__ import annotations

import pytest

from core.errors import InvalidInput, UnknownPolicy, UnknownSession
from core.params import ParamStore
from sim.types import Perturbation
from tools.context import ToolContext
from tools.understanding import tools as ut


@pytest.fixture(scope="module")
def ctx(tmp_path_factory: pytest.TempPathFactory):
    from policies.cards import CardRepository
    from sim.fake import SUITE, FakeBackend
    from tools.sessions import SessionManager

    sessions = SessionManager(max_sessions=3)
    sessions.register_backend(SUITE, FakeBackend())
    params = ParamStore(tmp_path_factory.mktemp("u") / "params.json")
    c = ToolContext({"sessions": lambda: sessions, "params": lambda: params, "cards": lambda: CardRepository()})
    yield c
    sessions.close_all()


def test_input_quality_reports_raw_metrics_score_and_threshold(ctx) -> None:
    sid = ctx.service("sessions").create("fake", 0, seed=0).session_id
    r = ut.check_input_quality.handler(ut.InputQualityInput(session_id=sid), ctx)
    assert set(r.raw) >= {"mean_grey", "laplacian_variance", "entropy_bits", "noise_sigma"}
    assert 0.0 <= r.score <= 1.0 and r.threshold == ctx.service("params").get("understanding.quality_threshold")
    assert r.verdict in ("ok", "poor")
    with pytest.raises(InvalidInput) as exc:  # the schema names the cameras: refused before the handler
        ut.check_input_quality.validate({"session_id": sid, "camera": "top"})
    assert exc.value.field == "camera"


def test_pose_uncertainty_separates_nominal_from_noisy_perception(ctx) -> None:
    sessions = ctx.service("sessions")
    calm = sessions.create("fake", 0, seed=0).session_id
    noisy = sessions.create("fake", 0, seed=0, perturbation=Perturbation("sensor_noise", 1.0)).session_id
    a = ut.check_pose_uncertainty.handler(ut.PoseUncertaintyInput(session_id=calm, window=8), ctx)
    b = ut.check_pose_uncertainty.handler(ut.PoseUncertaintyInput(session_id=noisy, window=8), ctx)
    assert a.verdict == "stable" and b.verdict == "uncertain"
    assert b.objects[0].name == "cube_1" and b.objects[0].position_std > a.objects[0].position_std
    with pytest.raises(UnknownSession):
        ut.check_pose_uncertainty.handler(ut.PoseUncertaintyInput(session_id="missing"), ctx)


def test_describe_scene_and_resolve(ctx) -> None:
    sid = ctx.service("sessions").live_ids()[0]
    d = ut.describe_scene_tool.handler(ut.DescribeSceneInput(session_id=sid), ctx)
    assert {o.name for o in d.objects} == {"cube_1", "plate_1"}
    r = ut.resolve_reference.handler(ut.ResolveInput(session_id=sid, expression="the cube"), ctx)
    assert r.names == ["cube_1"] and not r.ambiguous


def test_semantic_context_ranks_cards_and_rejects_unknown_policy(ctx) -> None:
    names = ctx.service("cards").names()
    r = ut.check_semantic_context.handler(ut.SemanticContextInput(instruction="open the top drawer of the cabinet"),
                                          ctx)
    assert {p.policy for p in r.per_policy} == set(names)
    assert all(-1.0 <= p.score <= 1.0 for p in r.per_policy) and r.per_policy[0].evidence
    with pytest.raises(UnknownPolicy):
        ut.check_semantic_context.handler(ut.SemanticContextInput(instruction="x", policies=["nope"]), ctx)
