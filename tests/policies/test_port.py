"""The policy base: what a policy that declares nothing optional gets, what the runner does with what
a policy declares, and that a wrapper offers what its policy offers (on the kinematic fake scene)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pytest

from core.errors import InvalidInput
from policies import registry
from policies.port import Policy, PolicyWrapper
from policies.runner import run_policy
from sim.fake import FakeSession
from sim.subtasks import Subtask
from sim.types import Observation

from .fakes import ArmAtHome

CUBE = Subtask("pick_place_on", "cube_1", "plate_1", "put the cube on the plate")


def scene(seed: int = 0) -> FakeSession:
    return ArmAtHome(seed=seed)


class Drift(Policy):
    """Declares only what every policy must: a name and ``act``. Keeps what it was shown."""

    name = "drift"

    def __init__(self) -> None:
        self.shown: list[tuple[str, dict[str, tuple[int, ...]]]] = []

    def act(self, obs: Observation) -> np.ndarray | None:
        self.shown.append(("act", {c: im.shape for c, im in obs.images.items()}))
        return np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0])


def test_a_policy_declaring_nothing_optional_has_the_base_defaults() -> None:
    p = Drift()
    assert (p.cameras, p.image_size, p.finish_steps, p.horizon) == ((), 128, 0, None)
    assert p.failure_reason is None and list(p.log) == [] and p.connect() == {}
    obs = scene().observe()
    p.bind_scene_map({"zone": np.zeros(3)})
    p.check(CUBE, obs)  # no competence check: it attempts whatever it is asked
    p.reset(CUBE, obs)
    p.close()


def test_a_policy_declaring_nothing_optional_runs_with_the_defaults() -> None:
    p = Drift()
    r = run_policy(scene(), p, CUBE, max_steps=7, finish_steps=30)
    assert (r.success, r.steps, r.failure_reason, r.policy) == (False, 7, "timeout", "drift")
    assert p.shown == [("act", {})] * 7  # no cameras declared: observations without images
    assert r.policy_log == [] and r.trajectory is not None and len(r.trajectory.nodes) == 8


def test_a_policy_without_a_name_or_an_act_cannot_be_built() -> None:
    class Nameless(Policy):
        def act(self, obs: Observation) -> np.ndarray | None:
            return None

    class Idle(Policy):
        name = "idle"

    with pytest.raises(TypeError, match="name"):
        Nameless()  # type: ignore[abstract]
    with pytest.raises(TypeError, match="act"):
        Idle()  # type: ignore[abstract]


def test_the_runner_renders_the_cameras_a_policy_declares_at_its_size() -> None:
    class Looker(Drift):
        cameras = ("agentview",)
        image_size = 32

        def check(self, subtask: Subtask, obs: Observation) -> None:
            self.shown.append(("check", {c: im.shape for c, im in obs.images.items()}))

        def reset(self, subtask: Subtask, obs: Observation) -> None:
            self.shown.append(("reset", {c: im.shape for c, im in obs.images.items()}))

    p = Looker()
    run_policy(scene(), p, CUBE, max_steps=3, record=False)
    agentview = {"agentview": (32, 32, 3)}
    assert p.shown == [("check", agentview), ("reset", agentview)] + [("act", agentview)] * 3


def test_the_runner_gives_a_policy_the_scenes_map_before_it_checks() -> None:
    class MappedScene(ArmAtHome):
        def region_positions(self) -> dict[str, np.ndarray]:
            return {"main_table_plate_region": self.observe().perception["plate_1"].position.copy()}

    class MapReader(Drift):
        def bind_scene_map(self, places: Mapping[str, np.ndarray]) -> None:
            self.shown.append(("map", {n: tuple(np.round(p, 3)) for n, p in places.items()}))

        def check(self, subtask: Subtask, obs: Observation) -> None:
            self.shown.append(("check", {}))

    s = MappedScene()
    plate = tuple(np.round(s.observe().perception["plate_1"].position, 3))
    p = MapReader()
    run_policy(s, p, CUBE, max_steps=1, record=False)
    assert p.shown[:2] == [("map", {"main_table_plate_region": plate}), ("check", {})]


def test_a_policy_that_says_why_it_stopped_is_quoted_in_the_message() -> None:
    class Explains(Drift):
        @property
        def failure_reason(self) -> str | None:
            return "the hand closed on nothing"

        def act(self, obs: Observation) -> np.ndarray | None:
            return None

    class Silent(Explains):
        @property
        def failure_reason(self) -> str | None:
            return None

    r = run_policy(scene(), Explains(), CUBE, max_steps=5)
    assert r.failure_reason == "policy_done_without_success" and r.message.endswith(
        "(drift: the hand closed on nothing)")
    assert not run_policy(scene(), Silent(), CUBE, max_steps=5).message.endswith(")")


def test_a_declared_wrap_up_outlasts_the_callers_shorter_one() -> None:
    """The cube is set on the plate by a scripted grasp; once On holds, a policy declaring 40 wrap-up
    steps is stepped on after a caller's 1 until its motion ends (here: 5 steps lifting away)."""

    class Places(Policy):
        name = "places"
        finish_steps = 40

        def reset(self, subtask: Subtask, obs: Observation) -> None:
            cube, plate = obs.perception["cube_1"].position, obs.perception["plate_1"].position
            self.goals = [(cube, -1.0), (cube, 1.0), (cube + [0, 0, 0.1], 1.0), (plate + [0, 0, 0.1], 1.0),
                          (plate + [0, 0, 0.02], 1.0), (plate + [0, 0, 0.02], -1.0)]
            self.retreat = 5

        def act(self, obs: Observation) -> np.ndarray | None:
            eef = obs.robot_state[7:10]
            while self.goals:
                goal, grip = self.goals[0]
                err = goal - eef
                if np.linalg.norm(err) > 0.004:
                    return np.concatenate([np.clip(err * 40.0, -1, 1), [0, 0, 0, grip]])
                self.goals.pop(0)
                return np.array([0, 0, 0, 0, 0, 0, grip], float)
            if self.retreat == 0:
                return None
            self.retreat -= 1
            return np.array([0, 0, 0.5, 0, 0, 0, -1.0])

    r = run_policy(scene(), Places(), CUBE, max_steps=200, record=False, finish_steps=1)
    assert r.success and "then 5 steps to release and retreat" in r.message, r.message


class Offers(Policy):
    """Declares every optional capability, each with a value unlike the base's default."""

    name = "offers"
    cameras = ("wrist",)
    image_size = 96
    finish_steps = 12
    horizon = 300

    def __init__(self) -> None:
        self.calls: list[Any] = []

    def check(self, subtask: Subtask, obs: Observation) -> None:
        self.calls.append("check")

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        self.calls.append("reset")

    def act(self, obs: Observation) -> np.ndarray | None:
        return np.full(7, 0.5)

    @property
    def failure_reason(self) -> str | None:
        return "its own reason"

    @property
    def log(self) -> Sequence[str]:
        return ["noted"]

    def bind_scene_map(self, places: Mapping[str, np.ndarray]) -> None:
        self.calls.append(("map", sorted(places)))

    def connect(self) -> dict[str, Any]:
        return {"server": "metadata"}

    def close(self) -> None:
        self.calls.append("close")


def test_a_wrapper_offers_what_its_policy_offers() -> None:
    inner = Offers()
    w = PolicyWrapper(inner)
    assert (w.name, w.cameras, w.image_size, w.finish_steps, w.horizon) == ("offers", ("wrist",), 96, 12, 300)
    assert (w.failure_reason, list(w.log)) == ("its own reason", ["noted"])
    assert w.connect() == {"server": "metadata"}
    obs = scene().observe()
    w.bind_scene_map({"b": np.zeros(3), "a": np.zeros(3)})
    w.check(CUBE, obs)
    w.reset(CUBE, obs)
    w.close()
    assert inner.calls == [("map", ["a", "b"]), "check", "reset", "close"]
    action = w.act(obs)
    assert action is not None and np.array_equal(action, np.full(7, 0.5))


def test_the_registry_refuses_a_factory_that_builds_no_policy() -> None:
    registry.register("not_a_policy", object, replace=True)  # type: ignore[arg-type]
    try:
        with pytest.raises(InvalidInput, match="not a policies.port.Policy") as err:
            registry.load_policy("not_a_policy")
        assert err.value.field == "policy"
    finally:
        registry.unregister("not_a_policy")



def test_the_first_step_the_goal_held_stays_recorded_after_it_no_longer_does() -> None:
    """LIBERO's criterion (sim/port.py ``goal_first_held_at``): set on the plate, then carried off again."""
    s = scene()

    def go(goal: np.ndarray, grip: float) -> None:
        for _ in range(200):
            err = goal - s.observe().robot_state[7:10]
            if np.linalg.norm(err) <= 0.004:
                break
            s.step(np.concatenate([np.clip(err * 40.0, -1, 1), [0, 0, 0, grip]]))
        s.step(np.array([0, 0, 0, 0, 0, 0, grip], float))

    obs = s.observe()
    cube, plate = obs.perception["cube_1"].position, obs.perception["plate_1"].position
    assert s.goal_first_held_at is None
    for goal, grip in ((cube, -1.0), (cube, 1.0), (cube + [0, 0, 0.1], 1.0), (plate + [0, 0, 0.1], 1.0),
                       (plate + [0, 0, 0.02], 1.0), (plate + [0, 0, 0.02], -1.0)):
        go(goal, grip)
    held = s.goal_first_held_at
    assert held is not None and s.goal_status().success
    for goal, grip in ((plate + [0, 0, 0.02], 1.0), (plate + [0, 0, 0.15], 1.0)):  # picked up again
        go(goal, grip)
    assert not s.goal_status().success and s.goal_first_held_at == held
    s.reset(seed=0)
    assert s.goal_first_held_at is None
