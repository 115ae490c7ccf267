"""Training bc_libero: seeded, checkpointed, resumable at any step.

The loop draws batches from both views of the data (lab/train/libero_data.py) with a NumPy generator
whose state is checkpointed with the network, the optimiser and the loss curve every
``ckpt_every`` steps and when the time budget of a call runs out; the next call with the same
data and config resumes from there, and the run ends bit-identical to one that was never stopped
(same thread count: float sums happen in the same order). The learning rate is a function of the
step (linear warm-up, then cosine), so it needs no scheduler state.

Loss: mean squared error over the action chunk, arm dimensions weighted 1, the gripper ``gripper_weight``.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lab.train.libero_data import LiberoData, batch, embeddings


@dataclass(frozen=True)
class LiberoTrainConfig:
    steps: int = 25000
    batch: int = 128
    lr: float = 5e-4
    weight_decay: float = 1e-4
    warmup: int = 500
    gripper_weight: float = 0.5
    chunk: int = 4
    gripper_lead: int = 3
    d: int = 128
    heads: int = 4
    self_layers: int = 1
    read_layers: int = 2
    ff: int = 256
    position_noise: float = 0.005  # m, on every token's position (perception is never exact)
    threads: int = 2
    ckpt_every: int = 250

    def net_config(self) -> Any:
        from policies.learned.scene_model import SceneNetConfig

        return SceneNetConfig(d=self.d, heads=self.heads, self_layers=self.self_layers,
                              read_layers=self.read_layers, ff=self.ff, chunk=self.chunk)


def lr_at(cfg: LiberoTrainConfig, step: int) -> float:
    if step < cfg.warmup:
        return cfg.lr * (step + 1) / cfg.warmup
    t = (step - cfg.warmup) / max(1, cfg.steps - cfg.warmup)
    return cfg.lr * 0.5 * (1 + math.cos(math.pi * min(1.0, t)))


@dataclass
class TrainState:
    net: Any
    step: int
    curve: list[float]
    seconds: float
    done: bool


def _normalisation(data: LiberoData, samples: np.ndarray, rng: np.random.Generator) -> tuple[Any, ...]:
    import torch

    pick = rng.choice(samples, size=min(len(samples), 20000), replace=False)
    b = batch(data, np.sort(pick))
    tok = b["tokens"][~b["pad"]]
    return (torch.from_numpy(tok.mean(0)), torch.from_numpy(tok.std(0)),
            torch.from_numpy(b["robot"].mean(0)), torch.from_numpy(b["robot"].std(0)))


def train(data: LiberoData, cfg: LiberoTrainConfig, seed: int, ckpt: Path, *, budget_s: float = float("inf"),
          log: Callable[[str], None] = print, data_key: str = "") -> TrainState:
    """Train (or resume from ``ckpt``) until ``cfg.steps`` or ``budget_s``; returns where it stands."""
    import torch

    from policies.learned.scene_model import SceneNet

    torch.set_num_threads(cfg.threads)
    key = json.dumps({"cfg": asdict(cfg), "seed": seed, "data": data_key}, sort_keys=True)
    samples = data.samples()
    lang_emb = torch.from_numpy(embeddings(data.instructions))
    vocab = torch.from_numpy(embeddings(data.texts))
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    net = SceneNet(cfg.net_config())
    net.set_normalisation(*_normalisation(data, samples, rng))
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    curve: list[float] = []
    resumed = (0.0, 0)
    step, seconds = 0, 0.0
    if ckpt.exists():
        blob = torch.load(ckpt, map_location="cpu", weights_only=False)
        if blob.get("key") == key:
            net.load_state_dict(blob["net"])
            opt.load_state_dict(blob["opt"])
            rng.bit_generator.state = blob["rng"]
            torch.set_rng_state(blob["torch_rng"])
            step, curve, seconds = int(blob["step"]), list(blob["curve"]), float(blob["seconds"])
            resumed = (float(blob["running"][0]), int(blob["running"][1]))
            log(f"[train] resuming at step {step}/{cfg.steps} ({seconds:.0f}s so far)")
        else:
            log("[train] checkpoint is of another run (config, seed or data differ): starting afresh")
    w = torch.ones(7)
    w[6] = cfg.gripper_weight
    t0 = time.monotonic()

    def save() -> None:
        ckpt.parent.mkdir(parents=True, exist_ok=True)
        tmp = ckpt.with_suffix(".tmp")
        torch.save({"key": key, "net": net.state_dict(), "opt": opt.state_dict(), "rng": rng.bit_generator.state,
                    "torch_rng": torch.get_rng_state(), "step": step, "curve": curve, "running": [running, k],
                    "seconds": seconds + time.monotonic() - t0}, tmp)
        tmp.replace(ckpt)

    net.train()
    running, k = resumed  # the loss curve's open interval, so a resumed run's curve is the same
    every = max(1, min(100, cfg.steps // 20))
    while step < cfg.steps:
        if time.monotonic() - t0 > budget_s:
            save()
            log(f"[train] budget reached at step {step}/{cfg.steps}; rerun to resume")
            return TrainState(net.eval(), step, curve, seconds + time.monotonic() - t0, False)
        for g in opt.param_groups:
            g["lr"] = lr_at(cfg, step)
        idx = rng.choice(samples, size=min(cfg.batch, len(samples)))
        b = batch(data, idx)
        tok = torch.from_numpy(b["tokens"])
        if cfg.position_noise > 0:
            noise = torch.randn(tok.shape[0], tok.shape[1], 3) * cfg.position_noise
            tok[..., 2:5] += noise  # rel and pos move together: the object is where it is perceived
            tok[..., 5:8] += noise
        pred = net(torch.from_numpy(b["robot"]), lang_emb[torch.from_numpy(b["lang"])], torch.from_numpy(b["skill"]),
                   tok, torch.from_numpy(b["text_ids"]).long(), vocab, torch.from_numpy(b["pad"]))
        loss = (((pred - torch.from_numpy(b["labels"])) ** 2) * w).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        step += 1
        running += float(loss.item())
        k += 1
        if step % every == 0 or step == cfg.steps:
            curve.append(running / k)
            running, k = 0.0, 0
            if step % (every * 5) == 0 or step == cfg.steps:
                log(f"[train] step {step}/{cfg.steps} loss {curve[-1]:.4f} ({seconds + time.monotonic() - t0:.0f}s)")
        if step % cfg.ckpt_every == 0 or step == cfg.steps:
            save()
    return TrainState(net.eval(), step, curve, seconds + time.monotonic() - t0, True)
