"""Scenes kept for the next session of their task (sim.scene_pool): what the pool holds and frees, and
that a session on a reused scene runs the episode a freshly built one runs, step for step."""

from __future__ import annotations

import numpy as np
import pytest

from sim.scene_pool import BuiltScene, ScenePool


class _Closing:
    def __init__(self) -> None:
        self.closed = 0

    def close(self) -> None:
        self.closed += 1


def _scene(key: str) -> BuiltScene:
    return BuiltScene(key, env=_Closing(), snapshot=None, renderer=_Closing())


def test_a_scene_is_handed_out_once_for_its_own_task_only() -> None:
    pool = ScenePool()
    a = _scene("a.bddl")
    pool.give(a)
    assert pool.take("a.bddl") is a and len(pool) == 0
    assert pool.take("a.bddl") is None
    assert a.env.closed == 0 and a.renderer.closed == 0


def test_a_session_of_another_task_frees_the_waiting_scene_first() -> None:
    pool = ScenePool()
    a = _scene("a.bddl")
    pool.give(a)
    assert pool.take("b.bddl") is None
    assert len(pool) == 0 and a.env.closed == 1 and a.renderer.closed == 1


def test_beyond_the_capacity_the_oldest_scene_is_closed() -> None:
    pool = ScenePool(capacity=1)
    a, b = _scene("a.bddl"), _scene("b.bddl")
    pool.give(a)
    pool.give(b)
    assert a.env.closed == 1 and b.env.closed == 0 and len(pool) == 1
    nothing = ScenePool(capacity=0)
    nothing.give(b)
    assert b.env.closed == 1 and len(nothing) == 0
    with pytest.raises(ValueError):
        ScenePool(capacity=-1)


def _run(session, actions: np.ndarray) -> list[np.ndarray]:
    states = [session.observe().robot_state]
    for a in actions:
        obs = session.step(a)
        states.append(np.concatenate([obs.robot_state, *(p.position for p in obs.perception.values())]))
    return states


@pytest.mark.sim
def test_an_episode_on_a_reused_scene_is_the_episode_on_a_fresh_build() -> None:
    from sim.session import create_session
    from sim.suites import get_task
    from sim.types import Perturbation

    task = get_task("libero_goal", "open_the_top_drawer_and_put_the_bowl_inside")
    actions = np.random.default_rng(5).uniform(-1, 1, size=(25, 7))
    pool = ScenePool()
    # another episode before the scene is handed on: other lights, another start, its own motion
    first = create_session(task, seed=4, perturbation=Perturbation("lighting", 0.9), scenes=pool)
    env = first.ground_truth()["env"]
    _run(first, actions[::-1])
    first.observe(cameras=("agentview",), size=64)
    first.close()
    assert len(pool) == 1
    reused = create_session(task, seed=3, scenes=pool)
    try:
        assert reused.ground_truth()["env"] is env and len(pool) == 0
        on_reused = _run(reused, actions)
        reused_goal = reused.goal_status().to_dict()
        reused_view = reused.observe(cameras=("agentview",), size=64).images["agentview"]
    finally:
        reused.close()
    fresh = create_session(task, seed=3)  # no pool: built anew
    try:
        assert fresh.ground_truth()["env"] is not env
        on_fresh = _run(fresh, actions)
        assert fresh.goal_status().to_dict() == reused_goal
        np.testing.assert_array_equal(fresh.observe(cameras=("agentview",), size=64).images["agentview"],
                                      reused_view)  # the first episode's lights are gone
    finally:
        fresh.close()
        pool.clear()
    assert len(on_reused) == len(on_fresh)
    for a, b in zip(on_reused, on_fresh, strict=True):
        np.testing.assert_array_equal(a, b)


_EXIT_WITH_A_WAITING_SCENE = """
from sim.scene_pool import SCENES
from sim.session import create_session
from sim.suites import get_task

s = create_session(get_task("libero_goal", "put_the_bowl_on_the_plate"), seed=0, scenes=SCENES)
s.observe(cameras=("agentview",), size=32)
s.close()
assert len(SCENES) == 1
"""


@pytest.mark.sim
def test_a_process_ending_with_a_waiting_scene_frees_it_while_egl_is_up() -> None:
    import os
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", _EXIT_WITH_A_WAITING_SCENE], capture_output=True, text=True,
                          timeout=300, env=dict(os.environ))
    assert done.returncode == 0, done.stderr[-2000:]
    assert "EGLError" not in done.stderr and "Exception ignored" not in done.stderr, done.stderr[-2000:]
