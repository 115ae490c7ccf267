"""Trainers behind `roboharness train NAME`: each regenerates one shipped weight file with a fixed seed.

A trainer is called as fn(tiny: bool, seed: int, out: str | None, **options) -> int. The BC trainers collect
the recipe's demonstrations (or reuse the per-spec cache) on an executor (lab/executor.py: this process,
a process pool or Ray), train and write the weights with a record.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from core.errors import NotFound
from core.paths import WEIGHTS_DIR, data_home
from lab.executor import Executor, SerialExecutor
from lab.expert.expert import MOTION_REVISIONS
from lab.train import libero, recipes, visual_encoder
from lab.train.bc import train
from lab.train.dataset import Demos, DemoSpec, collect

# The plan of starts the demos come from (lab.dev_starts) shapes them too: a new plan needs a new marker.
DEMO_STARTS_KEY = "|starts: lab.dev_starts"


def demo_cache_path(spec: DemoSpec, seed: int, noise_levels: tuple[float, ...]) -> Path:
    """Where one spec's demos are cached: named by a digest of everything that shapes them (the
    spec, seed, noise, their dev-split starts and, once a skill's scripted motion has changed, its
    revision)."""
    rev = MOTION_REVISIONS.get(spec.subtask.skill, 1)
    key = repr((spec, seed, noise_levels)) + (f"|motion r{rev}" if rev > 1 else "") + DEMO_STARTS_KEY
    digest = hashlib.sha1(key.encode()).hexdigest()[:12]
    return data_home() / "demos" / f"{digest}.npz"


@dataclass(frozen=True)
class SceneDemos:
    """The specs of one scene still to collect: what one executor item does, in one session."""

    specs: tuple[DemoSpec, ...]
    seed: int
    noise_levels: tuple[float, ...]


def collect_scene(work: SceneDemos) -> dict[str, Demos]:
    """Collect and cache one scene's specs (an executor's entry point, so module level)."""
    def save(spec: DemoSpec, d: Demos) -> None:  # cached as each spec ends: a long collection keeps its work
        d.save(demo_cache_path(spec, work.seed, work.noise_levels))

    return collect(work.specs, seed=work.seed, noise_levels=work.noise_levels, on_spec=save)


def gather_demos(specs: tuple[DemoSpec, ...], seed: int, noise_levels: tuple[float, ...],
                 reuse: bool, executor: Executor | None = None) -> Demos:
    """The demos of every spec: from the per-spec cache when ``reuse``, else collected afresh, one
    executor item per scene (default: this process). Each spec draws from its own generator, so the
    demos are the same whichever executor collected them."""
    parts: dict[str, Demos] = {}
    by_scene: dict[tuple[str, str], list[DemoSpec]] = {}
    for spec in specs:
        path = demo_cache_path(spec, seed, noise_levels)
        if reuse and path.exists():
            parts[spec.key] = Demos.load(path)
            print(f"[demos] {spec.key}: reusing {parts[spec.key].n_episodes} cached episodes")
        else:
            by_scene.setdefault((spec.suite, str(spec.task)), []).append(spec)
    works = [SceneDemos(tuple(group), seed, noise_levels) for group in by_scene.values()]
    with nullcontext(executor) if executor is not None else SerialExecutor() as ex:  # the caller's stays open
        for out in ex.map(collect_scene, works, ordered=True):
            parts.update(out.unwrap())
    return Demos.concat([parts[s.key] for s in specs])


def run_trainer(name: str, tiny: bool, seed: int, out: str | None, *, reuse_demos: bool | None = None,
                executor: Executor | None = None) -> int:
    """Collect demos (or reuse the cached ones), train, write the weight file and a training record.

    ``ROBOHARNESS_REUSE_DEMOS=1`` reuses the per-spec demo cache (same spec, seed, noise) and
    only trains; without it everything is regenerated from the simulator.
    """
    from policies.learned.model import save_weights

    recipe = recipes.RECIPES[name]
    specs = recipe.tiny_specs if tiny else recipe.specs
    cfg = recipe.tiny_train if tiny else recipe.train
    if reuse_demos is None:
        reuse_demos = os.environ.get("ROBOHARNESS_REUSE_DEMOS", "") == "1"
    t0 = time.monotonic()
    demos = gather_demos(specs, seed, tuple(recipe.noise_levels), reuse_demos, executor)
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


def train_articulated(tiny: bool = False, seed: int = 0, out: str | None = None,
                      executor: Executor | None = None) -> int:
    """`roboharness train bc_articulated`: the language-conditioned articulated + pick-place clone."""
    return run_trainer("bc_articulated", tiny, seed, out, executor=executor)


def train_pickplace(tiny: bool = False, seed: int = 0, out: str | None = None,
                    executor: Executor | None = None) -> int:
    """`roboharness train bc_pickplace`: the pick-and-place-focused, action-chunked clone."""
    return run_trainer("bc_pickplace", tiny, seed, out, executor=executor)


TRAINERS: dict[str, Callable[..., int]] = {
    "visual_encoder": visual_encoder.train,
    "bc_articulated": train_articulated,
    "bc_pickplace": train_pickplace,
    "bc_libero": libero.train_libero,
}

# the trainers that record demonstrations, and so take an executor for them
DEMO_TRAINERS: tuple[str, ...] = ("bc_articulated", "bc_pickplace", "bc_libero")


def load_trainer(name: str) -> Callable[..., int]:
    if name not in TRAINERS:
        raise NotFound(name, TRAINERS)
    return TRAINERS[name]
