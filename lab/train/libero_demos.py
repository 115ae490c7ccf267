"""Whole-task demonstrations for bc_libero: the privileged expert on every LIBERO task, from dev states.

One episode per (task, dev initial state, start variant), recorded as what the policy will see —
robot state, every perceived body's pose and box, every perceived joint value — plus the expert's
clean action and which planned subtask each step belongs to (lab/expert/episode.py). Raw
observations are stored rather than features, so the input adapter can change without re-simulating.

Start variants, the recovery data the other recipes use:

    clean   LIBERO's initial state as it is, no noise
    dart    DART-style noise on the executed arm action (std ``DART_NOISE``), clean labels
    moved   the hand first driven (unrecorded) to a random top-down pose above the table, then noise
            ``MOVED_NOISE``: the episode starts where another policy may have left the arm

Each episode is its own .npz under ``<data home>/demos/libero/`` named by suite, task, state and
variant, written when the episode ends (also when it fails: the file says so, and the successful
subtasks of a failed episode are still usable as subtask demonstrations). A rerun skips every file
that is current, so a stopped generation resumes where it stopped; ``budget_s`` ends a chunk in time.
A file is current when the expert's motion revision of every skill its plan used
(lab/expert/expert.py MOTION_REVISIONS) is the one it was recorded with: a skill whose scripted
motion changed is re-recorded wherever it was used, and nowhere else.
Only dev initial states are accepted (core/split.py).

``generate`` runs each task as one item of an executor (lab/executor.py: this process by default, a
local process pool, or Ray tasks on a cluster), the same executor the evaluation and memory seeding use.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable, Sequence
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.paths import data_home
from core.split import assert_dev
from lab.executor import Executor, SerialExecutor
from lab.expert.episode import run_task
from lab.expert.expert import MOTION_REVISIONS
from policies import primitives as P
from sim.session import create_session
from sim.subtasks import Subtask
from sim.suites import LIBERO_STEP_CAPS
from sim.types import Observation, TaskSpec

VARIANTS: tuple[str, ...] = ("clean", "dart", "moved")
DART_NOISE = 0.15
MOVED_NOISE = 0.05
# where a moved start puts the hand, relative to LIBERO's default grip-site position (m)
MOVED_BOX = ((-0.12, -0.2, -0.12), (0.12, 0.2, 0.08))
MOVED_STEPS = 60
MAX_STEPS_EACH = 600


@dataclass(frozen=True)
class DemoKey:
    suite: str
    task_index: int
    init_state: int
    variant: str

    def path(self, root: Path | None = None) -> Path:
        root = root or demo_root()
        return root / self.suite / f"{self.task_index:03d}" / f"s{self.init_state:02d}-{self.variant}.npz"

    def seed(self) -> int:
        """The episode's own seed (noise, moved start): from the key only, so a rerun repeats it."""
        return int(np.random.SeedSequence([self.task_index, self.init_state, VARIANTS.index(self.variant),
                                           sum(map(ord, self.suite))]).generate_state(1)[0])


def demo_root() -> Path:
    return data_home() / "demos" / "libero"


def variant_for(init_state: int, variants: Sequence[str] = VARIANTS) -> str:
    """The variant an initial state's one episode gets: the variants in turn over the states."""
    return variants[init_state % len(variants)]


class _Recorder:
    """Collects the per-step arrays of one episode (layout fixed from its first observation)."""

    def __init__(self, obs: Observation):
        self.bodies = sorted(obs.perception)
        self.joints = sorted(obs.articulation)
        self.rows: dict[str, list[np.ndarray | np.int16]] = {
            k: [] for k in ("robot", "pos", "quat", "box", "joints", "action", "stage")}

    def __call__(self, obs: Observation, action: np.ndarray, index: int, subtask: Subtask) -> None:
        r = self.rows
        r["robot"].append(np.asarray(obs.robot_state, np.float32))
        r["pos"].append(np.array([obs.perception[b].position for b in self.bodies], np.float32))
        r["quat"].append(np.array([obs.perception[b].quaternion for b in self.bodies], np.float32))
        box = np.zeros((len(self.bodies), 6), np.float32)
        for i, b in enumerate(self.bodies):
            if obs.perception[b].box is not None:
                box[i] = np.asarray(obs.perception[b].box, np.float32).reshape(-1)[:6]
        r["box"].append(box)
        r["joints"].append(np.array([obs.articulation[j] for j in self.joints], np.float32))
        r["action"].append(np.asarray(action, np.float32))
        r["stage"].append(np.int16(index))

    def arrays(self) -> dict[str, np.ndarray]:
        shapes = {"robot": (0, 16), "pos": (0, len(self.bodies), 3), "quat": (0, len(self.bodies), 4),
                  "box": (0, len(self.bodies), 6), "joints": (0, len(self.joints)), "action": (0, 7), "stage": (0,)}
        return {k: np.stack(v) if v else np.zeros(shapes[k], np.float32) for k, v in self.rows.items()}


def move_arm(session: Any, rng: np.random.Generator) -> None:
    """Drive the hand (unrecorded) to a random top-down pose in ``MOVED_BOX`` about its start."""
    obs = session.observe()
    home = np.asarray(obs.robot_state[7:10], float)
    lo, hi = (np.asarray(b, float) for b in MOVED_BOX)
    goal = P.top_down_pose(home + rng.uniform(lo, hi), yaw=float(rng.uniform(-0.6, 0.6)))
    ctx = P.MotionContext(obs)
    for a in P.move_to(ctx, goal, pos_tol=0.015, rot_tol=0.1, max_steps=MOVED_STEPS):
        ctx.obs = session.step(a)
    for _ in range(3):
        session.step(np.array([0, 0, 0, 0, 0, 0, -1.0]))


def record_episode(session: Any, key: DemoKey) -> dict[str, Any]:
    """Reset to the key's initial state, prepare its variant, run the expert, return the episode."""
    t0 = time.monotonic()
    rng = np.random.default_rng(key.seed())
    session.reset(seed=key.init_state, init_state=key.init_state)
    noise = 0.0
    if key.variant == "dart":
        noise = DART_NOISE
    elif key.variant == "moved":
        move_arm(session, rng)
        noise = MOVED_NOISE
    obs = session.observe()
    rec = _Recorder(obs)
    run = run_task(session, noise=noise, rng=rng, max_steps_each=MAX_STEPS_EACH, on_step=rec)
    plan = [{"skill": o.subtask.skill, "obj": o.subtask.obj, "target": o.subtask.target,
             "success": o.success, "steps": o.steps, "reason": o.reason} for o in run.outcomes]
    return {**rec.arrays(), "bodies": np.array(rec.bodies), "joint_names": np.array(rec.joints),
            "meta": np.array(json.dumps({
                "suite": key.suite, "task_index": key.task_index, "task": session.task.name,
                "instruction": session.task.instruction, "init_state": key.init_state, "variant": key.variant,
                "noise": noise, "success": run.success, "steps": run.steps, "plan": plan,
                "motion": motion_revisions(o.subtask.skill for o in run.outcomes),
                "wall_s": round(time.monotonic() - t0, 2)}))}


def save_episode(path: Path, episode: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **episode)
    tmp.replace(path)  # a file either exists whole or not at all: a killed run leaves no half episode


def load_meta(path: Path) -> dict[str, Any]:
    with np.load(path, allow_pickle=False) as z:
        return dict(json.loads(str(z["meta"])))


def motion_revisions(skills: Iterable[str]) -> dict[str, int]:
    return {s: MOTION_REVISIONS.get(s, 1) for s in sorted(set(skills))}


def is_current(path: Path) -> bool:
    """The episode file exists and was recorded with the expert's present motion for every skill it used
    (a file from before revisions were stored counts as revision 1 of each)."""
    return path.exists() and _recorded_with_present_motion(load_meta(path))


def _recorded_with_present_motion(meta: dict[str, Any]) -> bool:
    skills = [p["skill"] for p in meta.get("plan", [])]
    return bool(meta.get("motion", dict.fromkeys(skills, 1)) == motion_revisions(skills))


def task_keys(task: TaskSpec, states: Sequence[int], variants: Sequence[str] = VARIANTS) -> list[DemoKey]:
    return [DemoKey(task.suite, task.index, s, variant_for(s, variants)) for s in states]


def generate_task(task: TaskSpec, keys: Sequence[DemoKey], *, deadline: float = float("inf"),
                  root: Path | None = None, log: Callable[[str], None] = print) -> list[Path]:
    """Record every key of one task that has no file yet (one session for the task)."""
    todo = [k for k in keys if not is_current(k.path(root))]
    if not todo or time.monotonic() > deadline:
        return []
    done: list[Path] = []
    session = create_session(task, seed=0, init_state=todo[0].init_state)
    try:
        for k in todo:
            if time.monotonic() > deadline:
                break
            ep = record_episode(session, k)
            save_episode(k.path(root), ep)
            meta = json.loads(str(ep["meta"]))
            log(f"[demos] {task.suite}/{task.index} s{k.init_state} {k.variant}: "
                f"{'ok' if meta['success'] else 'FAIL'} {meta['steps']} steps {meta['wall_s']}s")
            done.append(k.path(root))
    finally:
        session.close()
    return done


@dataclass(frozen=True)
class TaskDemos:
    """One task's episodes to record: what one executor item does, in a session of its own."""

    task: TaskSpec
    keys: tuple[DemoKey, ...]
    deadline: float  # wall-clock time (time.time) after which no new episode starts: workers share it
    root: str | None  # None: the data home's demo folder (on a cluster: a filesystem every worker mounts)


def record_task(work: TaskDemos) -> list[str]:
    """Record ``work``'s missing episodes (an executor's entry point, so module level); returns their paths."""
    left = work.deadline - time.time()
    paths = generate_task(work.task, work.keys, deadline=time.monotonic() + left,
                          root=Path(work.root) if work.root else None, log=lambda m: print(m, flush=True))
    return [str(p) for p in paths]


def generate(tasks: Sequence[TaskSpec], states: Sequence[int], *, budget_s: float = float("inf"),
             variants: Sequence[str] = VARIANTS, executor: Executor | None = None, root: Path | None = None,
             log: Callable[[str], None] = print) -> int:
    """Record the missing episodes of ``tasks`` x dev ``states``, one executor item per task (default: this
    process, one task after another); returns how many were written. An item that fails is reported and
    the others go on: its episodes are still missing, so a rerun records them."""
    assert_dev(states, "init_state")
    deadline = time.time() + budget_s
    works = []
    for t in tasks:
        keys = tuple(task_keys(t, states, variants))
        if any(not is_current(k.path(root)) for k in keys):
            works.append(TaskDemos(t, keys, deadline, str(root) if root else None))
    written = 0
    with nullcontext(executor) if executor is not None else SerialExecutor() as ex:  # the caller's stays open
        for out in ex.map(record_task, works):
            if out.error is not None:
                log(f"[demos] {out.item.task.suite}/{out.item.task.index}: {out.error}")
                continue
            written += len(out.value)
    return written


def missing(tasks: Sequence[TaskSpec], states: Sequence[int], variants: Sequence[str] = VARIANTS,
            root: Path | None = None) -> int:
    return sum(not is_current(k.path(root)) for t in tasks for k in task_keys(t, states, variants))


def cost(root: Path | None = None) -> dict[str, Any]:
    """What generation has cost so far: episodes, successes, sim steps and seconds (per demo, total)."""
    metas = [load_meta(p) for p in sorted((root or demo_root()).glob("*/*/*.npz")) if not p.name.endswith(".tmp.npz")]
    if not metas:
        return {"episodes": 0}
    wall = np.array([m["wall_s"] for m in metas])
    return {"episodes": len(metas), "successes": sum(m["success"] for m in metas),
            "steps": int(sum(m["steps"] for m in metas)), "seconds_total": round(float(wall.sum()), 1),
            "seconds_per_demo": round(float(wall.mean()), 2),
            "steps_per_second": round(sum(m["steps"] for m in metas) / max(float(wall.sum()), 1e-9), 1)}


def report(root: Path | None = None) -> list[dict[str, Any]]:
    """Per recorded task: episodes, expert successes, the successes that fit LIBERO's step cap for the
    suite (a clone paced like its teacher cannot finish within the cap where the teacher does not),
    median steps of the successes, and whether every file is current."""
    rows = []
    for task_dir in sorted(p for p in (root or demo_root()).glob("*/*") if p.is_dir()):
        files = sorted(f for f in task_dir.glob("*.npz") if not f.name.endswith(".tmp.npz"))
        if not files:
            continue
        metas = [load_meta(f) for f in files]
        suite = task_dir.parent.name
        cap = LIBERO_STEP_CAPS.get(suite)
        ok = [m["steps"] for m in metas if m["success"]]
        rows.append({"suite": suite, "task": int(task_dir.name), "name": metas[0].get("task", ""),
                     "episodes": len(metas), "success": len(ok),
                     "within_cap": sum(cap is None or n <= cap for n in ok), "cap": cap if cap is not None else "",
                     "median_steps": int(np.median(ok)) if ok else "",
                     "stale": sum(not _recorded_with_present_motion(m) for m in metas),
                     "wall_s": round(sum(m["wall_s"] for m in metas), 1)})
    return rows


def main(argv: list[str] | None = None) -> int:
    """python -m lab.train.libero_demos [--suite S ...] [--states N] [--budget-min M]: one resumable chunk;
    --report: what has been recorded, per task, as a Markdown table."""
    import argparse

    from core.split import libero_states
    from sim.suites import LIBERO_SUITES, list_tasks

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--suite", action="append", help="suites to record (default: all five)")
    ap.add_argument("--task", type=int, action="append", help="only these task indices")
    ap.add_argument("--states", type=int, default=25, help="dev initial states per task, from 0")
    ap.add_argument("--budget-min", type=float, default=20.0)
    ap.add_argument("--report", action="store_true", help="print the recorded episodes per task and stop")
    args = ap.parse_args(argv)
    if args.report:
        from lab.report import markdown_table

        rows = report()
        print(markdown_table(rows) if rows else "no episodes recorded under " + str(demo_root()))
        print(json.dumps(cost()))
        return 0
    tasks = [t for s in (args.suite or LIBERO_SUITES) for t in list_tasks(s) if not args.task or t.index in args.task]
    states = libero_states("dev", args.states)
    n = generate(tasks, states, budget_s=args.budget_min * 60, log=lambda m: print(m, flush=True))
    print(json.dumps({"written": n, "missing": missing(tasks, states), **cost()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
