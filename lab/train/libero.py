"""`roboharness train bc_libero`: demonstrations, training set, training, weight file — each resumable.

    recipe      every task of LIBERO's four standard suites, one episode per training state (dev initial
                states 0-14), and every task of libero_90 at dev states 0-4; the start variants in turn
                over the states (lab/train/libero_demos.py); tiny: one short task, one state
    demos       generated where missing (a stopped run resumes at the next missing episode)
    data        the training set built from the episode files, cached under a digest of them
    training    checkpointed (lab/train/libero_train.py); a stopped run resumes at its last checkpoint
    weights     policies/weights/bc_libero.pt (tiny: the data home), with the training record

A call given a time budget stops where the budget runs out and says so (exit code 3); calling it
again continues. Nothing here reads a test-split state: the recipe's states come from core/split.py.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from core.paths import WEIGHTS_DIR, data_home
from core.split import libero_states
from lab.executor import Executor
from lab.train import libero_data, libero_demos
from lab.train.libero_train import LiberoTrainConfig, train
from sim.suites import STANDARD_SUITES, get_task, list_tasks
from sim.types import TaskSpec

INCOMPLETE = 3  # exit code of a call that stopped at its budget; call again to resume
NAME = "bc_libero"


@dataclass(frozen=True)
class RecipePart:
    """Tasks recorded at the same dev initial states."""

    tasks: tuple[tuple[str, int], ...]
    states: tuple[int, ...]


@dataclass(frozen=True)
class LiberoRecipe:
    parts: tuple[RecipePart, ...]
    train: LiberoTrainConfig

    @property
    def tasks(self) -> tuple[tuple[str, int], ...]:
        return tuple(t for p in self.parts for t in p.tasks)

    @property
    def states(self) -> tuple[int, ...]:
        """Every dev state some part trains on."""
        return tuple(sorted({s for p in self.parts for s in p.states}))


# Sized so that recording and training fit one sitting on 2 CPU cores: the four standard suites at 15
# states (600 episodes) and libero_90 at 5 (450: its 90 tasks share 21 scenes, so fewer states per
# task still show each scene many times), about 50 min of recording on two processes, then 25,000
# steps of training (about as many passes over the larger set as 15,000 made over the four suites').
TRAIN_STATES = 15
LIBERO_90_STATES = 5
# the dev states the recipe does not train on: the card is measured there, never on what was trained
HELD_OUT_STATES: tuple[int, ...] = tuple(libero_states("dev", start=TRAIN_STATES))


def full_recipe() -> LiberoRecipe:
    standard = tuple((s, t.index) for s in STANDARD_SUITES for t in list_tasks(s))
    ninety = tuple(("libero_90", t.index) for t in list_tasks("libero_90"))
    return LiberoRecipe((RecipePart(standard, tuple(libero_states("dev", TRAIN_STATES))),
                         RecipePart(ninety, tuple(libero_states("dev", LIBERO_90_STATES)))),
                        LiberoTrainConfig())


def tiny_recipe() -> LiberoRecipe:
    # libero_goal's bowl onto the stove: its shortest demonstration (about 125 steps)
    return LiberoRecipe((RecipePart((("libero_goal", 1),), (0,)),), LiberoTrainConfig(
        steps=40, batch=32, d=32, heads=2, ff=64, self_layers=1, read_layers=1, warmup=5, ckpt_every=10,
        threads=1))


def part_tasks(part: RecipePart) -> list[TaskSpec]:
    return [get_task(s, i) for s, i in part.tasks]


def episode_files(recipe: LiberoRecipe, root: Path | None = None) -> list[Path]:
    """The recipe's recorded episodes that exist, in recipe order."""
    out = []
    for part in recipe.parts:
        for task in part_tasks(part):
            for k in libero_demos.task_keys(task, part.states):
                if libero_demos.is_current(k.path(root)):
                    out.append(k.path(root))
    return out


def work_dir(tiny: bool) -> Path:
    return data_home() / "train" / (f"{NAME}-tiny" if tiny else NAME)


def _weights_meta(recipe: LiberoRecipe, data: libero_data.LiberoData, state: Any, seed: int, tiny: bool,
                  files: list[Path]) -> dict[str, Any]:
    metas = [libero_demos.load_meta(f) for f in files]
    return {
        "policy": NAME, "seed": seed, "tiny": tiny, "train_config": asdict(recipe.train),
        "tasks": sorted({f"{m['suite']}/{m['task_index']}" for m in metas}),
        "states": list(recipe.states), "episodes": len(files),
        "parts": [{"suites": sorted({s for s, _ in p.tasks}), "tasks": len(p.tasks), "states": list(p.states)}
                  for p in recipe.parts],
        "episodes_succeeded": sum(m["success"] for m in metas),
        # the expert's motion revision of each skill the demonstrations used (lab/expert/expert.py)
        "motion": dict(sorted({k: v for m in metas for k, v in m.get("motion", {}).items()}.items())),
        "samples": int(data.n), "samples_task_view": int(data.task_ok.sum()),
        "samples_subtask_view": int(data.sub_ok.sum()),
        "instructions": len(data.instructions), "token_texts": data.texts,
        "max_subtask_steps": int(max((p.get("steps", 0) for m in metas for p in m["plan"] if p["success"]),
                                     default=0)),
        "max_episode_steps": int(max((m["steps"] for m in metas), default=0)),
        "demo_seconds": round(sum(m["wall_s"] for m in metas), 1),
        "train_seconds": round(state.seconds, 1), "train_steps": state.step,
        "loss_first": state.curve[0] if state.curve else None, "loss_last": state.curve[-1] if state.curve else None,
        "loss_curve": [round(x, 5) for x in state.curve],
    }


def run(tiny: bool = False, seed: int = 0, out: str | None = None, *, budget_min: float | None = None,
        partial: bool = False, executor: Executor | None = None, log: Callable[[str], None] = print) -> int:
    """The whole pipeline; returns 0 when the weight file is written, INCOMPLETE when the budget ran out."""
    from policies.learned.scene_model import save_scene_weights

    recipe = tiny_recipe() if tiny else full_recipe()
    budget = float("inf") if budget_min is None else budget_min * 60
    t0 = time.monotonic()
    for part in recipe.parts:
        libero_demos.generate(part_tasks(part), part.states, budget_s=budget - (time.monotonic() - t0),
                              executor=executor, log=log)
    left = sum(libero_demos.missing(part_tasks(p), p.states) for p in recipe.parts)
    if left and not partial:
        log(f"[{NAME}] {left} demonstration episodes still to record; rerun to resume")
        return INCOMPLETE
    files = episode_files(recipe)
    cfg = recipe.train
    key = libero_data.digest(files, cfg.chunk, cfg.gripper_lead)
    cache = work_dir(tiny) / f"data-{key}.npz"
    if cache.exists():
        data = libero_data.LiberoData.load(cache)
    else:
        data = libero_data.build(files, chunk=cfg.chunk, lead=cfg.gripper_lead, seed=seed)
        data.save(cache)
    log(f"[{NAME}] {len(files)} episodes, {data.n} steps ({int(data.task_ok.sum())} task view, "
        f"{int(data.sub_ok.sum())} subtask view), {len(data.instructions)} instructions")
    state = train(data, cfg, seed, work_dir(tiny) / f"ckpt-{seed}.pt", data_key=key, log=log,
                  budget_s=budget - (time.monotonic() - t0))
    if not state.done:
        return INCOMPLETE
    meta = _weights_meta(recipe, data, state, seed, tiny, files)
    default = data_home() / "weights" / f"{NAME}-tiny.pt" if tiny else WEIGHTS_DIR / f"{NAME}.pt"
    path = save_scene_weights(state.net, Path(out) if out else default, meta)
    log(json.dumps({k: meta[k] for k in ("episodes", "samples", "loss_first", "loss_last", "demo_seconds",
                                          "train_seconds")}))
    log(f"[{NAME}] wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


def train_libero(tiny: bool = False, seed: int = 0, out: str | None = None, budget_min: float | None = None,
                 executor: Executor | None = None) -> int:
    """`roboharness train bc_libero`: ``ROBOHARNESS_TRAIN_PARTIAL=1`` trains on the episodes recorded so far."""
    return run(tiny, seed, out, budget_min=budget_min, partial=os.environ.get("ROBOHARNESS_TRAIN_PARTIAL") == "1",
               executor=executor)
