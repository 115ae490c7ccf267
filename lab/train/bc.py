"""Behaviour-cloning training: a BCNet fitted to demonstrations, seeded end to end.

Training is seeded end to end (torch, numpy, batch order; single-threaded torch so that float sums
happen in one order), so the same demos and seed give the same weights bit for bit.

Loss: mean squared error over the action chunk, arm dimensions weighted 1 and the gripper 0.5 (its
labels are ±1 and the policy thresholds it at 0, so precision there matters less than in motion).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.errors import InvalidInput
from lab.train.dataset import Demos
from policies.learned.language import LANG_DIM, embed_many
from sim.subtasks import SKILLS


@dataclass(frozen=True)
class TrainConfig:
    steps: int = 4000
    batch: int = 256
    lr: float = 1e-3
    weight_decay: float = 1e-5
    hidden: int = 256
    layers: int = 3
    chunk: int = 1
    gripper_weight: float = 0.5
    state_noise: float = 0.0  # extra Gaussian noise on standardised inputs (regularises)
    skill_input: bool = False  # also feed the subtask's skill, one-hot over sim.subtasks.SKILLS
    gripper_lead: int = 0  # close-gripper labels start this many steps early (see chunk_labels)


def chunk_labels(demos: Demos, chunk: int, gripper_lead: int = 0) -> np.ndarray:
    """(N, chunk, 7): the next ``chunk`` expert actions of each sample's episode (last one repeated).

    ``gripper_lead``: a gripper label is closed (+1) when the expert closes within that many steps
    after it. The expert closes at one step per episode, with the fingers still open, among many
    open-fingered approach steps labelled open, so a clone arriving a few mm off waits there with
    its hand open; releases are unchanged (a label already open stays open unless a close follows)."""
    n = len(demos.actions)
    out = np.empty((n, chunk, 7), dtype=np.float32)
    ends = np.zeros(n, dtype=int)
    for e in np.unique(demos.episode):
        idx = np.nonzero(demos.episode == e)[0]
        ends[idx] = idx[-1]
    for k in range(chunk):
        out[:, k] = demos.actions[np.minimum(np.arange(n) + k, ends)]
        for j in range(1, gripper_lead + 1):
            ahead = demos.actions[np.minimum(np.arange(n) + k + j, ends), 6]
            out[:, k, 6] = np.maximum(out[:, k, 6], ahead)
    return out


def train(demos: Demos, cfg: TrainConfig, seed: int, log: Callable[[str], None] = print
          ) -> tuple[Any, list[float]]:
    """Fit a BCNet to the demos; returns the net and the loss curve (mean loss per interval)."""
    import torch

    from policies.learned.model import BCNet, NetConfig

    if len(demos.states) == 0:

        raise InvalidInput("no demonstrations to train on", field="demos")
    torch.manual_seed(seed)
    torch.set_num_threads(1)
    rng = np.random.default_rng(seed)
    states = torch.from_numpy(demos.states.astype(np.float32))
    lang_ep = torch.from_numpy(embed_many(demos.instructions))
    lang = lang_ep[torch.from_numpy(demos.episode.astype(np.int64))]
    labels = torch.from_numpy(chunk_labels(demos, cfg.chunk, cfg.gripper_lead))
    net = BCNet(NetConfig(state_dim=states.shape[1], lang_dim=LANG_DIM, hidden=cfg.hidden,
                          layers=cfg.layers, chunk=cfg.chunk, skills=SKILLS if cfg.skill_input else ()))
    skill = _sample_skills(net, demos)
    net.set_normalisation(states.mean(0), states.std(0))
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, cfg.steps))
    w = torch.ones(7)
    w[6] = cfg.gripper_weight
    curve: list[float] = []
    running = 0.0
    n = len(states)
    t0 = time.monotonic()
    every = max(1, min(100, cfg.steps // 20))  # about 20 points on the curve, one per 100 steps at most
    net.train()
    for step in range(cfg.steps):
        idx = torch.from_numpy(rng.integers(0, n, size=min(cfg.batch, n)))
        x = states[idx]
        if cfg.state_noise > 0:
            x = x + torch.randn_like(x) * net.state_std * cfg.state_noise
        pred = net(x, lang[idx], None if skill is None else skill[idx])
        loss = (((pred - labels[idx]) ** 2) * w).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        running += loss.item()
        if (step + 1) % every == 0 or step + 1 == cfg.steps:
            k = (step % every) + 1
            curve.append(running / k)
            running = 0.0
            if (step + 1) % 1000 == 0:
                log(f"[train] step {step + 1}/{cfg.steps} loss {curve[-1]:.4f} ({time.monotonic() - t0:.0f}s)")
    net.eval()
    return net, curve


def _sample_skills(net: Any, demos: Demos) -> Any:
    """(N, K) skill one-hot of each sample (its episode's skill), or None for a net without skill input."""
    import torch

    if not net.cfg.skills:
        return None
    return net.skill_onehot(demos.skills)[torch.from_numpy(demos.episode.astype(np.int64))]


def evaluate_loss(net: Any, demos: Demos) -> float:
    """Mean loss of a net on a demo set (the same weighting as training)."""
    import torch

    with torch.no_grad():
        lang = torch.from_numpy(embed_many(demos.instructions))[torch.from_numpy(demos.episode.astype(np.int64))]
        pred = net(torch.from_numpy(demos.states), lang, _sample_skills(net, demos))
        labels = torch.from_numpy(chunk_labels(demos, net.cfg.chunk))
        return float(((pred - labels) ** 2).mean())
