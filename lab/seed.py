"""Seeding the memory: real rollouts in LIBERO, so a fresh install has a useful memory bank.

Two sources, both deterministic for a given seed:
- recordings on disk (``$ROBOHARNESS_HOME/recordings/*.npz``, written by
  :func:`memory_store.records.save_recording`), imported as they are;
- rollouts run now (on any executor of lab/executor.py: this process, a pool, a Ray cluster): for
  each (task, subtask) of :data:`SEED_PLAN`, the privileged scripted expert
  (demonstrations, what the learned policies are trained on) and every registered local policy that
  accepts the subtask, from several LIBERO initial states, recorded through ``policies.runner`` with
  an image every few steps. Success is LIBERO's own goal predicate; failures are stored too (they
  are what the statistics and the Memory Bridge need to know).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.paths import data_home
from core.split import assert_dev_starts
from lab.executor import Executor, SerialExecutor
from lab.expert.expert import PrivilegedExpert
from memory_store.records import TrajectoryRecord, content_key, load_recording
from policies.registry import list_policies, load_policy
from policies.runner import run_policy
from sim.session import create_session
from sim.subtasks import Subtask
from sim.suites import LIBERO_SUITES, get_task


@dataclass(frozen=True)
class SeedItem:
    suite: str
    task: str
    skill: str
    obj: str
    target: str | None
    instruction: str
    max_steps: int
    # joint -> (low, high) written after each reset (e.g. a drawer open for a put-in demo)
    set_joints: tuple[tuple[str, float, float], ...] = ()
    # only these of the seed policies (None: all); the expert runs regardless
    policies: tuple[str, ...] | None = None


# roboharness_lh pick-and-place outside TAMP's object set, where bc_pickplace has lh demonstrations
# (lab/train/recipes.py LH_PICKPLACE): the expert's demo and bc_pickplace's rollout of each, so
# retrieval, the statistics and the Memory Bridge know these scenes. lh scenes have no fixed initial
# states: the layouts are drawn by seed (seed + k for the k-th of the initial-state slots).
_LH_PICKPLACE_SEED: tuple[tuple[str, str, str, bool | None, str], ...] = (
    ("lh08_tray_collect", "cookies_1", "wooden_tray_1_contain_region", True, "put the cookies in the tray"),
    ("lh02_pan_stove", "butter_1", "chefmate_8_frypan_1", None, "put the butter on the frying pan"),
    ("lh09_side_center_bowls", "glazed_rim_porcelain_ramekin_1", "flat_stove_1_cook_region", None,
     "put the ramekin on the stove"),
)
# roboharness_lh articulated stages that bc_articulated has demonstrations of (lab/train/recipes.py
# lh_articulated_specs): the expert's demo and bc_articulated's rollout of each (TAMP refuses these
# skills, bc_pickplace has no data for them). lh01's drawer is set to a free closed value, as in its
# demos: LIBERO's Close sampling can sink it into the cabinet's base, where no pull frees it.
_LH_ARTICULATED_SEED: tuple[tuple[str, str, str, tuple[tuple[str, float, float], ...], str], ...] = (
    ("lh01_drawer_bowls", "open", "wooden_cabinet_1_top_region", (("wooden_cabinet_1_top_level", 0.0, 0.0015),),
     "open the top drawer of the cabinet"),
    ("lh05_drawer_ketchup", "close", "wooden_cabinet_1_top_region", (), "close the top drawer of the cabinet"),
    ("lh02_pan_stove", "turn_on", "flat_stove_1", (), "turn on the stove"),
    ("lh07_stove_bowl_wine", "turn_on", "flat_stove_1", (), "turn on the stove"),
    ("lh04_microwave_bowls", "close", "microwave_1", (), "close the microwave"),
)
SEED_PLAN: tuple[SeedItem, ...] = (
    SeedItem("libero_goal", "put_the_bowl_on_the_plate", "pick_place_on", "akita_black_bowl_1", "plate_1",
             "put the bowl on the plate", 300),
    SeedItem("libero_goal", "open_the_middle_drawer_of_the_cabinet", "open", "wooden_cabinet_1_middle_region", None,
             "open the middle drawer of the cabinet", 300),
    SeedItem("libero_goal", "turn_on_the_stove", "turn_on", "flat_stove_1", None, "turn on the stove", 400),
    *(SeedItem("roboharness_lh", task, "pick_place_on" if inside is None else "pick_place_in", obj, target,
               instruction, 300, policies=("bc_pickplace",))
      for task, obj, target, inside, instruction in _LH_PICKPLACE_SEED),
    *(SeedItem("roboharness_lh", task, skill, obj, None, instruction, 400, set_joints=joints,
               policies=("bc_articulated",))
      for task, skill, obj, joints, instruction in _LH_ARTICULATED_SEED),
)
# Local policies tried on every seed subtask (those not registered are skipped; remote ones such as
# pi05_libero need a running policy server and are left out). bc_libero covers LIBERO's scenes only: the
# lh items name the policies their data is for.
SEED_POLICIES: tuple[str, ...] = ("tamp", "bc_pickplace", "bc_articulated", "bc_libero")


def available_seed_policies() -> tuple[str, ...]:

    registered = set(list_policies())
    return tuple(p for p in SEED_POLICIES if p in registered)


def recordings_dir() -> Path:
    return data_home() / "recordings"


def import_recordings(store: Any, folder: Path | None = None) -> int:
    """Add every recording in ``folder`` not imported before (sorted by name: reproducible order).
    A file's sha256 is its content key, stored with the rollout in one transaction: importing twice, or
    again after a crash at any point, adds each recording once."""
    n = 0
    for path in sorted((folder or recordings_dir()).glob("*.npz")):
        key = content_key("recording", hashlib.sha256(path.read_bytes()).hexdigest())
        if store.get_meta(key) is not None or store.trajectory_for_key(key) is not None:
            continue  # either mark counts: the trajectory's own content key, or a separate meta marker
        store.add_trajectory(load_recording(path), key=key)
        n += 1
    return n


def rollout_start(item: SeedItem, init: int | None, k: int, seed: int) -> dict[str, Any]:
    """The start of an item's ``k``-th rollout: LIBERO's fixed initial state ``init``, or a layout drawn
    by seed (lh and user scenes have no stored states: seed + k for the k-th of the initial-state slots)."""
    return {"seed": seed + k, "init_state": init if item.suite in LIBERO_SUITES else None}


def planned_starts(
    plan: Iterable[SeedItem], init_states: Iterable[int | None], seed: int
) -> list[tuple[int, int | None]]:
    """Every (seed, initial state) the seed rollouts of ``plan`` start from: what the dev-only guard checks."""
    inits = tuple(init_states)
    return [(st["seed"], st["init_state"]) for item in plan
            for st in (rollout_start(item, init, k, seed) for k, init in enumerate(inits))]
@dataclass(frozen=True)
class SeedWork:
    """One plan item's rollouts still to run: what one executor task does, in one simulator session."""

    item: SeedItem
    runs: tuple[tuple[int, int | None, str, str], ...]  # (k, initial state, policy name, done key)
    seed: int
    image_every: int


@dataclass
class SeedRollout:
    done_key: str
    name: str
    init: int | None
    record: TrajectoryRecord | None  # None: the policy refused the subtask (out of its competence)
    success: bool
    steps: int
    failure_reason: str | None
    message: str


def run_seed_work(work: SeedWork) -> list[SeedRollout]:
    """Run one item's rollouts in a session of its own (the executor's entry point; stores nothing)."""
    item = work.item
    task = get_task(item.suite, item.task)
    subtask = Subtask(item.skill, item.obj, item.target, item.instruction)
    first_k, first_init = work.runs[0][0], work.runs[0][1]
    session = create_session(task, **rollout_start(item, first_init, first_k, work.seed))
    out = []
    try:
        for k, init, name, done_key in work.runs:
            session.reset(**rollout_start(item, init, k, work.seed))
            if item.set_joints:
                from lab.train.dataset import set_joints

                set_joints(session, item.set_joints, np.random.default_rng([work.seed, k]))
            policy = PrivilegedExpert(session) if name == "privileged_expert" else load_policy(name)
            rollout = run_policy(session, policy, subtask, item.max_steps, record_images_every=work.image_every)
            refused = rollout.failure_reason == "out_of_competence" or rollout.trajectory is None
            out.append(SeedRollout(done_key, name, init, None if refused else rollout.trajectory,
                                   bool(rollout.success), int(rollout.steps), rollout.failure_reason,
                                   rollout.message))
    finally:
        session.close()
    return out


def run_seed_rollouts(store: Any, *, plan: Iterable[SeedItem] = SEED_PLAN,
                      init_states: Iterable[int | None] = (0, 1, 2),
                      policies: Iterable[str] = SEED_POLICIES, include_expert: bool = True, seed: int = 0,
                      image_every: int = 10, log: Callable[[str], None] = print,
                      executor: Executor | None = None) -> dict[str, int]:
    """Run and record the seed rollouts; returns counts. Each (subtask, initial state, policy, seed) done
    is noted in the database, so a rerun only adds what is missing (e.g. a newly registered policy).

    Each plan item is one task of ``executor`` (default: this process); the rollouts come back to this
    process and are stored in plan order, so the bank is the same whichever executor ran them."""

    plan, init_states = tuple(plan), tuple(init_states)
    # memory is learned from: retrieval, the statistics routing weighs and the Memory Bridge read it back
    assert_dev_starts(planned_starts(plan, init_states, seed), "memory seeding")
    available = set(list_policies())
    wanted = [p for p in policies if p in available]
    counts = {"stored": 0, "successes": 0, "out_of_competence": 0, "already_done": 0}
    init_states = tuple(init_states)
    works = []
    for item in plan:
        fixed = item.suite in LIBERO_SUITES  # lh and user layouts are drawn by seed, not stored states
        item_policies = [p for p in wanted if item.policies is None or p in item.policies]
        runs = []
        for k, init in enumerate(init_states):
            for name in (["privileged_expert"] if include_expert else []) + item_policies:
                parts: tuple[object, ...] = (f"{item.suite}/{item.task}", init, name, seed)
                if not fixed:  # several subtasks of one lh class may be seeded: name the subtask
                    parts += (item.skill, item.obj)
                done_key = content_key("seed-rollout", *parts)
                if store.get_meta(done_key) is not None or store.trajectory_for_key(done_key) is not None:
                    counts["already_done"] += 1
                else:
                    runs.append((k, init, name, done_key))
        if runs:
            works.append(SeedWork(item, tuple(runs), seed, image_every))
    with nullcontext(executor) if executor else SerialExecutor() as ex:  # the caller's is the caller's to close
        for outcome in ex.map(run_seed_work, works, ordered=True):
            item = outcome.item.item
            for r in outcome.unwrap():
                if r.record is None:
                    store.set_meta(r.done_key, "out_of_competence")
                    counts["out_of_competence"] += 1
                    log(f"  {r.name:18s} {item.task} init {r.init}: not attempted ({r.message})")
                    continue
                r.record.context.setdefault("source", "demonstration" if r.name == "privileged_expert" else "rollout")
                r.record.context["init_state"] = r.init
                store.add_trajectory(r.record, key=r.done_key)  # the key is the done-marker, in one transaction
                counts["stored"] += 1
                counts["successes"] += int(r.success)
                result = "success" if r.success else f"failure ({r.failure_reason}: {r.message})"
                log(
                    f"  {r.name:18s} {item.task} init {r.init}: {result} in {r.steps} steps "
                    f"({len(r.record.nodes)} nodes)"
                )
            log(f"{item.task}: {outcome.run_s:.0f} s")
    return counts
