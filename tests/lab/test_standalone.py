"""The standalone evaluation's episode loop and tables: success, and why an episode failed."""

from __future__ import annotations

import numpy as np

from lab.eval.standalone import run_whole_task, tables
from sim.types import ROBOT_STATE_DIM, GoalStatus, Observation, PredicateStatus


class _Session:
    """A hand that moves by each action's first three numbers (cm), whose goal holds once it is 5 cm up."""

    instruction = "lift the hand"

    def __init__(self) -> None:
        self.state = np.zeros(ROBOT_STATE_DIM)
        self.state[7:10] = (0.0, 0.0, 1.0)
        self.state[10:14] = (1.0, 0.0, 0.0, 0.0)
        self.state[14:16] = (0.04, -0.04)

    def observe(self) -> Observation:
        return Observation(step=0, robot_state=self.state.copy(), perception={})

    def step(self, action: np.ndarray) -> Observation:
        self.state[7:10] += 0.01 * np.asarray(action[:3])
        return self.observe()

    def goal_status(self) -> GoalStatus:
        up = self.state[9] >= 1.05
        return GoalStatus(up, float(up), [PredicateStatus("(Up hand)", bool(up))])


class _Policy:
    def __init__(self, actions: list[np.ndarray]) -> None:
        self.actions = actions

    def start_task(self, instruction: str, obs: Observation, max_steps: int) -> None:
        self.t = 0

    def act(self, obs: Observation) -> np.ndarray | None:
        self.t += 1
        return self.actions[min(self.t - 1, len(self.actions) - 1)]


def _a(dz: float, grip: float = -1.0) -> np.ndarray:
    return np.array([0, 0, dz, 0, 0, 0, grip], float)


def test_a_success_ends_the_episode_at_once():
    r = run_whole_task(_Session(), _Policy([_a(1.0)]), max_steps=50)
    assert r["success"] and r["steps"] == 5 and r["reason"] == ""


def test_a_failure_says_for_how_long_the_hand_stood_still_and_what_is_unmet():
    # two steps up, then nothing: a clone at a fixed point of its own, its hand open
    r = run_whole_task(_Session(), _Policy([_a(1.0), _a(1.0), _a(0.0)]), max_steps=30)
    assert not r["success"] and r["reason"] == "step cap" and r["steps"] == 30
    assert r["still_steps"] == 28 and r["open"] and r["unmet"] == ["(Up hand)"]
    assert "still its last 28 steps (open)" in r["why"] and "unmet (Up hand)" in r["why"]
    moving = run_whole_task(_Session(), _Policy([_a(0.1)]), max_steps=30)  # slow, never there, never still
    assert moving["still_steps"] == 0 and "still" not in moving["why"]
    rows = [{"suite": "s", "task_index": 0, "task": "t", "init_state": 25 + i, **x} for i, x in enumerate((r, moving))]
    per_suite, per_task = tables(rows)
    assert per_suite[0]["successes"] == 0 and "s25: step cap, the hand still" in per_task[0]["failures"]
