"""The run_policy tool on a real LIBERO session, through the tool registry and a ToolContext."""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

from core.errors import InvalidInput, UnknownPolicy
from policies import registry
from tools.catalog import build_registry
from tools.context import ToolContext
from tools.registry import ToolRegistry
from tools.sessions import SessionManager

from .fakes import HoldPolicy, PickPlaceOnlyPolicy

pytestmark = pytest.mark.sim


class TinyTextEncoder:
    """Character-trigram hashing encoder: real, deterministic, no model download."""

    kind, name, version, dim = "text", "trigram-hash", "1", 64

    def encode(self, items: Sequence[Any]) -> np.ndarray:
        out = np.zeros((len(items), self.dim), np.float32)
        for i, s in enumerate(items):
            s = f"  {s}  "
            for j in range(len(s) - 2):
                out[i, zlib.crc32(s[j:j + 3].encode()) % self.dim] += 1.0
        return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-9)


class MeanColourEncoder:
    kind, name, version, dim = "visual", "mean-colour", "1", 3

    def encode(self, items: Sequence[Any]) -> np.ndarray:
        return np.array([np.asarray(im, np.float32).reshape(-1, 3).mean(0) / 255.0 + 1e-3 for im in items],
                        np.float32)


class Borrowed:
    """Lends the package's shared session to a SessionManager without letting it close it."""

    def __init__(self, sim: Any) -> None:
        self._sim = sim

    def __getattr__(self, name: str) -> Any:
        return getattr(self._sim, name)

    def close(self) -> None:
        pass


class BorrowBackend:
    def __init__(self, sim: Any) -> None:
        self.sim = sim

    def list_suites(self) -> list[str]:
        return ["libero_goal"]

    def list_tasks(self, suite: str) -> list[Any]:
        return [self.sim.task]

    def get_task(self, suite: str, name_or_index: str | int) -> Any:
        return self.sim.task

    def create(self, task: Any, seed: int, init_state: int | None, perturbation: Any, session_id: str) -> Any:
        self.sim.reset(seed=seed, init_state=init_state)
        return Borrowed(self.sim)


@pytest.fixture(scope="module")
def policies_registered():
    registry.register("test_bowl_mover", PickPlaceOnlyPolicy, replace=True)
    registry.register("test_hold", HoldPolicy, replace=True)
    yield
    registry.unregister("test_bowl_mover")
    registry.unregister("test_hold")


@pytest.fixture
def setup(goal_session, policies_registered, tmp_path):
    from memory_store.db import MemoryStore

    mgr = SessionManager(max_sessions=1, libero=BorrowBackend(goal_session))
    live = mgr.create("libero_goal", 0, seed=0, init_state=0)
    store = MemoryStore(tmp_path / "mem.sqlite", TinyTextEncoder(), MeanColourEncoder())
    with_memory = ToolContext({"sessions": lambda: mgr, "memory": lambda: store})
    without_memory = ToolContext({"sessions": lambda: mgr})
    yield live.session_id, with_memory, without_memory, store
    store.close()


REG: ToolRegistry = build_registry(("tools.policy_tools",))
BOWL = {"skill": "pick_place_on", "obj": "akita_black_bowl_1", "target": "plate_1",
        "instruction": "put the bowl on the plate"}


def _call(ctx: ToolContext, args: dict[str, Any], *, progress=None, cancelled=None):
    t = REG.get("run_policy")
    return t.handler(REG.validate("run_policy", args), ctx.child(progress, cancelled))


def test_run_policy_succeeds_reports_progress_and_stores_the_rollout(setup):
    sid, ctx, _, store = setup
    events: list[tuple[float, float | None, str | None]] = []
    res = _call(ctx, {"session_id": sid, "policy": "test_bowl_mover", "subtask": BOWL, "max_steps": 400,
                      "record_images_every": 50}, progress=lambda d, t, m: events.append((d, t, m)))
    assert res.success and res.failure_reason is None and res.predicate == "(On akita_black_bowl_1 plate_1)"
    assert 50 < res.steps < 400 and len(res.terminal_robot_state.eef_pos) == 3
    assert [e[0] for e in events] == sorted(e[0] for e in events) and events[-1][1] == 400
    assert res.trajectory_id is not None and res.memory_note == "stored in the memory store"
    traj, nodes = store.get_trajectory(res.trajectory_id)
    assert len(nodes) == res.steps + 1


def test_out_of_competence_costs_no_step(setup):
    sid, ctx, _, _ = setup
    res = _call(ctx, {"session_id": sid, "policy": "test_bowl_mover",
                      "subtask": {"skill": "open", "obj": "wooden_cabinet_1_top_region"}})
    assert not res.success and res.failure_reason == "out_of_competence" and res.steps == 0
    assert res.trajectory_id is None


def test_without_memory_the_result_says_so(setup):
    sid, _, ctx, _ = setup
    res = _call(ctx, {"session_id": sid, "policy": "test_hold", "subtask": BOWL, "max_steps": 5})
    assert res.failure_reason == "timeout" and res.steps == 5
    assert res.trajectory_id is None and "not configured" in res.memory_note


def test_cancellation_ends_the_run(setup):
    sid, ctx, _, _ = setup
    calls = {"n": 0}

    def cancelled() -> bool:
        calls["n"] += 1
        return calls["n"] > 4

    res = _call(ctx, {"session_id": sid, "policy": "test_hold", "subtask": BOWL, "max_steps": 100},
                cancelled=cancelled)
    assert res.failure_reason == "cancelled" and res.steps == 4


def test_bad_input_names_the_field(setup):
    sid, ctx, _, _ = setup
    with pytest.raises(UnknownPolicy) as e:
        _call(ctx, {"session_id": sid, "policy": "test_bowl_mover2", "subtask": BOWL})
    assert "test_bowl_mover" in e.value.suggestions
    with pytest.raises(InvalidInput) as e2:
        REG.validate("run_policy", {"session_id": sid, "policy": "test_hold", "subtask": BOWL, "max_steps": 10**6})
    assert e2.value.field == "max_steps"
    with pytest.raises(InvalidInput) as e3:
        _call(ctx, {"session_id": sid, "policy": "test_hold", "subtask": {"skill": "pick_place_on", "obj": "x"}})
    assert e3.value.field == "subtask.target"


def test_a_subtask_naming_the_wrong_kind_is_refused_before_any_policy_acts(setup, goal_session):
    """The misparse of a libero_spatial task: a drawer region as the object to move onto the plate. It
    once reached LIBERO's predicate code and came back `internal` (KeyError) from every policy."""
    sid, ctx, _, _ = setup
    scene = goal_session.scene_names()
    assert {"wooden_cabinet_1", "flat_stove_1"} <= scene.articulated and "plate_1" in scene.objects
    assert scene.regions["wooden_cabinet_1_top_region"] == "wooden_cabinet_1"
    for subtask, field in (({"skill": "pick_place_on", "obj": "wooden_cabinet_1_top_region", "target": "plate_1"},
                            "subtask.obj"),
                           ({"skill": "pick_place_in", "obj": "akita_black_bowl_1", "target": "plate_1"},
                            "subtask.target"),
                           ({"skill": "open", "obj": "plate_1"}, "subtask.obj")):
        with pytest.raises(InvalidInput) as exc:
            _call(ctx, {"session_id": sid, "policy": "test_bowl_mover", "subtask": subtask})
        assert exc.value.field == field, exc.value.message
    res = _call(ctx, {"session_id": sid, "policy": "test_hold", "subtask": BOWL, "max_steps": 2})
    assert res.steps == 2  # the session is fine and no step was spent on the refused ones


def test_run_policy_is_in_the_catalog():
    assert "run_policy" in build_registry().names()


class _Truths:
    """A simulator whose predicates hold as listed (the ledger's own logic, without a rollout)."""

    def __init__(self, true: set[str]) -> None:
        self.true = true

    def evaluate(self, predicates: list[str]) -> list[Any]:
        from sim.types import PredicateStatus

        return [PredicateStatus(p, p in self.true) for p in predicates]


@pytest.mark.parametrize("success", [True, False])
def test_a_run_reports_the_earlier_successes_it_undid_and_the_ledger_keeps_what_holds(success):
    from types import SimpleNamespace

    from tools.policy_tools import _undone

    butter, pudding, stove = "(On butter_1 pan_1)", "(On pudding_1 pan_1)", "(TurnOn flat_stove_1)"
    live = SimpleNamespace(achieved=[butter, stove], sim=_Truths({stove} | ({pudding} if success else set())))
    assert _undone(live, pudding, success) == [butter]  # the pudding pushed the butter out
    assert live.achieved == [stove] + ([pudding] if success else [])
    live.sim.true.add(butter)  # a later run puts the butter back: nothing more undone, both tracked again
    assert _undone(live, butter, True) == [] and live.achieved[-1] == butter


def test_every_region_the_scene_reports_is_a_target_a_subtask_may_name(goal_session):
    """describe_scene lists regions by the names the session reports (a workspace zone by its neutral name);
    run_policy checks a subtask's target against the scene's names: the two are the same set, so a plan
    that puts something in a zone describe_scene gave it is not refused as naming nothing in the scene."""
    from sim.regions import is_zone
    from sim.subtasks import Subtask, check_in_scene

    scene = goal_session.scene_names()
    assert set(goal_session.region_names()) == set(scene.regions)
    zones = [r for r in goal_session.region_names() if is_zone(r)]
    assert zones
    for zone in zones:
        check_in_scene(Subtask("pick_place_on", "plate_1", zone), scene)  # accepted: no InvalidInput
