"""The learned policies' pipeline on a real LIBERO session: DART demos, training, shipped weights, rollout.

One libero_goal session (module fixture) serves every test here; the expert is the real privileged
expert, the policy the shipped weights.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lab.dev_starts import measure_start
from lab.train.bc import TrainConfig, chunk_labels, evaluate_loss, train
from lab.train.dataset import Demos, DemoSpec, _collect_spec, default_expert
from lab.train.evaluate import rollout
from lab.train.recipes import GOAL_SCENE
from sim.subtasks import Subtask

pytestmark = pytest.mark.sim
WEIGHTS = Path(__file__).resolve().parents[2] / "policies" / "weights"
OPEN_MIDDLE = DemoSpec(*GOAL_SCENE, Subtask("open", "wooden_cabinet_1_middle_region"), 1)


class RecordingSession:
    """The real session, with every executed action kept (to see the DART noise)."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.executed: list[np.ndarray] = []

    def step(self, action: np.ndarray) -> Any:
        self.executed.append(np.asarray(action, dtype=float).copy())
        return self.inner.step(action)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


class RecordingExpert:
    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.labels: list[np.ndarray] = []

    def reset(self, subtask: Subtask, obs: Any) -> None:
        self.inner.reset(subtask, obs)

    def act(self, obs: Any) -> np.ndarray | None:
        a = self.inner.act(obs)
        if a is not None:
            self.labels.append(np.clip(np.asarray(a, dtype=float), -1, 1))
        return a


@pytest.fixture(scope="module")
def session() -> Iterator[Any]:
    from sim.session import create_session
    from sim.suites import get_task

    s = create_session(get_task(*GOAL_SCENE), seed=0)
    yield s
    s.close()


@pytest.fixture(scope="module")
def demos(session: Any) -> tuple[Demos, RecordingSession, RecordingExpert]:
    rec = RecordingSession(session)
    expert = RecordingExpert(default_expert(session))
    d = _collect_spec(rec, expert, OPEN_MIDDLE, seed=0, n_init=session.n_init_states, noise_levels=(0.3,))
    return d, rec, expert


def test_dart_demos_label_clean_expert_actions_and_execute_noisy_ones(demos: Any) -> None:
    d, rec, expert = demos
    assert d.n_episodes == 1 and d.info["stats"][OPEN_MIDDLE.key]["kept"] == 1
    assert d.states.shape[0] == d.actions.shape[0] == len(expert.labels) > 50
    assert np.allclose(d.actions, np.array(expert.labels, dtype=np.float32))
    executed = np.array(rec.executed[-len(expert.labels):])
    assert np.abs(executed[:, :3] - d.actions[:, :3]).mean() > 0.05  # the arm was perturbed
    assert np.array_equal(executed[:, 6], d.actions[:, 6])  # the gripper never is
    assert d.instructions[0] in ("open the middle drawer of the cabinet", "open the middle drawer",
                                 "pull the middle drawer of the cabinet open")


def test_chunk_labels_repeat_the_last_action_at_episode_end(demos: Any) -> None:
    d = demos[0]
    lab = chunk_labels(d, 3)
    assert np.array_equal(lab[0, 1], d.actions[1]) and np.array_equal(lab[-1, 2], d.actions[-1])


def test_tiny_training_lowers_the_loss(demos: Any) -> None:
    d = demos[0]
    untrained, _ = train(d, TrainConfig(steps=1, lr=0.0, hidden=64, layers=2), seed=0)
    trained, curve = train(d, TrainConfig(steps=150, hidden=64, layers=2), seed=0)
    assert evaluate_loss(trained, d) < 0.5 * evaluate_loss(untrained, d)
    assert curve[-1] < curve[0]


def test_training_is_deterministic_given_the_seed(demos: Any) -> None:
    d = demos[0]
    cfg = TrainConfig(steps=40, hidden=32, layers=2, chunk=2)
    a, _ = train(d, cfg, seed=7)
    b, _ = train(d, cfg, seed=7)
    c, _ = train(d, cfg, seed=8)
    sa, sb, sc = a.state_dict(), b.state_dict(), c.state_dict()
    assert all(np.array_equal(sa[k].numpy(), sb[k].numpy()) for k in sa)
    assert not all(np.array_equal(sa[k].numpy(), sc[k].numpy()) for k in sa)


@pytest.mark.parametrize("name", ["bc_articulated", "bc_pickplace"])
def test_shipped_weights_load_small_and_say_what_they_were_trained_on(name: str) -> None:
    from policies.learned.model import load_weights

    path = WEIGHTS / f"{name}.pt"
    assert path.stat().st_size < 2 * 1024 * 1024
    net, meta = load_weights(path)
    assert meta["policy"] == name and meta["episodes"] >= 20 and not meta["tiny"]
    expected = {"open", "close", "turn_on", "turn_off", "pick_place_on"} if name == "bc_articulated" \
        else {"pick_place_on"}
    assert expected <= set(meta["skills"])


def test_shipped_articulated_policy_opens_a_drawer_in_libero(session: Any) -> None:
    from policies.learned.policy import ArticulatedBCPolicy

    policy = ArticulatedBCPolicy()
    spec = DemoSpec(*GOAL_SCENE, Subtask("open", "wooden_cabinet_1_middle_region",
                                         instruction="open the middle drawer of the cabinet"), 0)
    # An ~80% policy, not a script: most of three episodes on dev starts held out from its demos.
    results = [rollout(session, policy, spec, **measure_start(i, session.n_init_states)) for i in range(3)]
    assert sum(r["success"] for r in results) >= 2, results


def test_the_instruction_alone_selects_which_drawer_to_reach(session: Any) -> None:
    """Both drawers closed: pose and joint inputs are identical, only the words differ."""
    from policies.learned.policy import ArticulatedBCPolicy

    policy = ArticulatedBCPolicy()
    obs = session.reset(seed=1, init_state=session.n_init_states - 2)
    moves = []
    for text in ("open the top drawer of the cabinet", "open the middle drawer of the cabinet"):
        policy.reset(Subtask("open", "wooden_cabinet_1_top_region", instruction=text), obs)
        moves.append(policy.act(obs))
    assert np.linalg.norm(moves[0][:3] - moves[1][:3]) > 0.05, moves


@pytest.mark.slow
def test_tiny_trainer_writes_a_loadable_weight_file(tmp_path: Path) -> None:
    from lab.train.trainers import train_articulated
    from policies.learned.model import load_weights

    out = tmp_path / "tiny.pt"
    assert train_articulated(tiny=True, seed=0, out=str(out)) == 0
    _, meta = load_weights(out)
    assert meta["tiny"] and meta["episodes"] == 1 and meta["loss_last"] < meta["loss_first"]
