"""Behaviour-cloning training, and the two trainers behind `roboharness train bc_articulated|bc_pickplace`.

Training is seeded end to end (torch, numpy, batch order; single-threaded torch so that float sums
happen in one order), so the same demos and seed give the same weights bit for bit.

Loss: mean squared error over the action chunk, arm dimensions weighted 1 and the gripper 0.5 (its
labels are ±1 and the policy thresholds it at 0, so precision there matters less than in motion).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.paths import WEIGHTS_DIR, data_home
from policies.learned.dataset import Demos, DemoSpec
from policies.learned.language import LANG_DIM, embed_many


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
    from sim.subtasks import SKILLS

    if len(demos.states) == 0:
        from core.errors import InvalidInput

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


def demo_cache_path(spec: DemoSpec, seed: int, noise_levels: tuple[float, ...]) -> Path:
    """Where one spec's demos are cached: named by a digest of everything that shapes them (the
    spec, seed, noise and, once a skill's scripted motion has changed, its revision)."""
    from policies.expert import MOTION_REVISIONS

    rev = MOTION_REVISIONS.get(spec.subtask.skill, 1)
    key = repr((spec, seed, noise_levels)) + (f"|motion r{rev}" if rev > 1 else "")
    digest = hashlib.sha1(key.encode()).hexdigest()[:12]
    return data_home() / "demos" / f"{digest}.npz"


def gather_demos(specs: tuple[DemoSpec, ...], seed: int, noise_levels: tuple[float, ...],
                 reuse: bool) -> Demos:
    """The demos of every spec: from the per-spec cache when ``reuse``, else collected afresh."""
    from policies.learned.dataset import collect

    parts: dict[str, Demos] = {}
    todo = []
    for spec in specs:
        path = demo_cache_path(spec, seed, noise_levels)
        if reuse and path.exists():
            parts[spec.key] = Demos.load(path)
            print(f"[demos] {spec.key}: reusing {parts[spec.key].n_episodes} cached episodes")
        else:
            todo.append(spec)
    if todo:
        def save(spec: DemoSpec, d: Demos) -> None:
            d.save(demo_cache_path(spec, seed, noise_levels))

        fresh = collect(todo, seed=seed, noise_levels=noise_levels, on_spec=save)
        parts.update(fresh)
    return Demos.concat([parts[s.key] for s in specs])


def run_trainer(name: str, tiny: bool, seed: int, out: str | None, *, reuse_demos: bool | None = None) -> int:
    """Collect demos (or reuse the cached ones), train, write the weight file and a training record.

    ``ROBOHARNESS_REUSE_DEMOS=1`` reuses the per-spec demo cache (same spec, seed, noise) and
    only trains; without it everything is regenerated from the simulator.
    """
    from policies.learned import recipes
    from policies.learned.model import save_weights

    recipe = recipes.RECIPES[name]
    specs = recipe.tiny_specs if tiny else recipe.specs
    cfg = recipe.tiny_train if tiny else recipe.train
    if reuse_demos is None:
        reuse_demos = os.environ.get("ROBOHARNESS_REUSE_DEMOS", "") == "1"
    t0 = time.monotonic()
    demos = gather_demos(specs, seed, tuple(recipe.noise_levels), reuse_demos)
    t_demo = time.monotonic() - t0
    net, curve = train(demos, cfg, seed)
    # A tiny run never overwrites the shipped weights unless told to.
    default = data_home() / "weights" / f"{name}-tiny.pt" if tiny else WEIGHTS_DIR / f"{name}.pt"
    target = Path(out) if out else default
    meta = {
        "policy": name,
        "seed": seed,
        "tiny": tiny,
        "train_config": asdict(cfg),
        "noise_levels": list(recipe.noise_levels),
        "episodes": demos.n_episodes,
        "samples": int(len(demos.states)),
        "skills": sorted(set(demos.skills)),
        "training_specs": sorted(set(demos.spec_keys)),
        "instructions": sorted(set(demos.instructions)),
        "max_demo_steps": int(max(np.bincount(demos.episode))) if len(demos.episode) else 0,
        "loss_first": curve[0],
        "loss_last": curve[-1],
        "demo_stats": demos.info.get("stats", {}),
        "demo_seconds": round(t_demo, 1),
        "train_seconds": round(time.monotonic() - t0 - t_demo, 1),
    }
    path = save_weights(net, target, meta)
    print(json.dumps({k: meta[k] for k in ("policy", "episodes", "samples", "loss_first", "loss_last",
                                          "demo_seconds", "train_seconds")}))
    print(f"[train] wrote {path} ({path.stat().st_size / 1024:.0f} KiB)")
    return 0


def train_articulated(tiny: bool = False, seed: int = 0, out: str | None = None) -> int:
    """`roboharness train bc_articulated`: the language-conditioned articulated + pick-place clone."""
    return run_trainer("bc_articulated", tiny, seed, out)


def train_pickplace(tiny: bool = False, seed: int = 0, out: str | None = None) -> int:
    """`roboharness train bc_pickplace`: the pick-and-place-focused, action-chunked clone."""
    return run_trainer("bc_pickplace", tiny, seed, out)
