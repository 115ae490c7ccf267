"""Synthetic demonstration banks with a known progress variable, for the bridge's tests and benchmark.

Each trajectory is a smooth, seeded Panda-like approach: joints move from a varied start posture
toward a varied pre-grasp posture, the grip site descends from above the table toward an object,
the gripper stays open. The true phase τ ∈ [0, 1] of every node is known, so a progress estimator
can be checked against ground truth and a handoff target's true progress measured.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridge.targets import AnchorWindow
from sim.types import ROBOT_STATE_DIM

Q_HOME = np.array([0.0, 0.2, 0.0, -2.6, 0.0, 2.95, 0.79])
Q_GOAL = np.array([0.05, 0.75, 0.02, -2.0, 0.0, 2.75, 0.79])
P_HOME = np.array([-0.10, 0.0, 1.15])
P_GOAL = np.array([0.02, 0.05, 0.98])
QUAT_DOWN = np.array([1.0, 0.0, 0.0, 0.0])  # grip-site frame pointing down (x y z w)


@dataclass
class SyntheticBank:
    trajectories: list[np.ndarray]  # each (L, 16)
    phases: list[np.ndarray]  # each (L,) true progress τ ∈ [0, 1]


def make_state(q: np.ndarray, p: np.ndarray, quat: np.ndarray = QUAT_DOWN, grip: float = 0.04) -> np.ndarray:
    s = np.zeros(ROBOT_STATE_DIM)
    s[0:7], s[7:10], s[10:14], s[14:16] = q, p, quat / np.linalg.norm(quat), (grip, grip)
    return s


def state_at(phase: float, q_off: np.ndarray | None = None, p_off: np.ndarray | None = None) -> np.ndarray:
    """The noiseless demonstration state at phase τ (smooth-step timing), with optional offsets."""
    w = phase * phase * (3 - 2 * phase)
    q = Q_HOME + w * (Q_GOAL - Q_HOME) + (0 if q_off is None else q_off)
    p = P_HOME + w * (P_GOAL - P_HOME) + (0 if p_off is None else p_off)
    return make_state(q, p)


def make_bank(n_traj: int = 20, length: int = 60, seed: int = 0, start_noise: float = 0.05,
              step_noise: float = 0.003) -> SyntheticBank:
    rng = np.random.default_rng(seed)
    trajs, phases = [], []
    for _ in range(n_traj):
        q_off = rng.normal(scale=start_noise, size=7)
        p_off = rng.normal(scale=start_noise / 4, size=3)
        tau = np.linspace(0.0, 1.0, length)
        states = np.stack([state_at(t, q_off, p_off) for t in tau])
        states[:, 0:10] += rng.normal(scale=step_noise, size=(length, 10))
        trajs.append(states)
        phases.append(tau)
    return SyntheticBank(trajs, phases)


def anchors_at_phase(bank: SyntheticBank, phase: float, k: int | None = None) -> list[AnchorWindow]:
    """One anchor per trajectory (the first k) at the node closest to ``phase``: what retrieval of the
    next subtask's start returns."""
    out = []
    for i, (states, tau) in enumerate(zip(bank.trajectories, bank.phases, strict=True)):
        if k is not None and i >= k:
            break
        j = int(np.argmin(np.abs(tau - phase)))
        out.append(AnchorWindow(f"n{i}:{j}", f"traj{i}", states, j, similarity=1.0, policy="synthetic"))
    return out


def true_phase(bank: SyntheticBank, states: np.ndarray) -> np.ndarray:
    """Ground-truth progress of arbitrary states: the phase of the nearest demonstration node."""
    all_s = np.concatenate(bank.trajectories)
    all_t = np.concatenate(bank.phases)
    d = np.linalg.norm(np.atleast_2d(states)[:, None, :] - all_s[None], axis=2)
    return all_t[np.argmin(d, axis=1)]
