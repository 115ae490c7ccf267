"""Demonstrations for behaviour cloning: the privileged expert's rollouts in real LIBERO sessions.

Collection is DART-style (Laskey et al. 2017): the *executed* action is the expert's action plus
Gaussian noise on the arm dimensions, while the *label* stays the expert's clean action, so the data
contain the small drifts a clone will make and the expert's correction from them. Only demos that end
with the subtask's goal predicate true are kept. Each demo starts from a dev-split start of
``lab.dev_starts`` (one of LIBERO's fixed initial states 0-19, or a layout seed below 500) with the
robot in LIBERO's default configuration; articulated parts may be set open/on first
(a scene-state choice, not a robot one) so that close / turn-off demos exist in the same scene.

A ``Demos`` set is plain arrays (saved as .npz) so training never needs a simulator.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import OutOfCompetence
from lab.dev_starts import demo_start
from lab.expert.expert import PrivilegedExpert
from policies import primitives as P
from policies.learned.features import STATE_DIM, Grounding, ground, resolve_perceived, state_features
from policies.learned.instructions import instructions_for
from sim.session import create_session
from sim.subtasks import ARTICULATED_SKILLS, Subtask
from sim.suites import get_task
from sim.types import Observation, TaskSpec

HOLD_OPEN = np.array([0, 0, 0, 0, 0, 0, -1.0])


ArmBox = tuple[tuple[float, float, float], tuple[float, float, float]]


@dataclass(frozen=True, repr=False)
class DemoSpec:
    """Demos of one subtask in one LIBERO task's scene."""

    suite: str
    task: str | int
    subtask: Subtask
    n: int
    # joint name -> (low, high): set uniformly in this range after reset, before the expert starts
    set_joints: tuple[tuple[str, float, float], ...] = ()
    max_steps: int = 400
    # (low, high) offsets (m, world frame) from the subtask object's perceived position: before the
    # episode starts the arm is driven (unrecorded) to a top-down pose at a uniform point of that box,
    # so the demos start where another policy may have left the hand, not only at LIBERO's default.
    arm_start: ArmBox | None = None
    # Names a start that makes this spec its own data set beside another of the same subtask and
    # scene (e.g. "partly_open": an open from a drawer pushed part way shut, beside the open from
    # closed); it is part of the key, so the two keep separate cache entries, training_specs and rows.
    variant: str = ""

    @property
    def key(self) -> str:
        tgt = f"->{self.subtask.target}" if self.subtask.target else ""
        arm = "+arm_start" if self.arm_start else ""
        var = f"+{self.variant}" if self.variant else ""
        return f"{self.subtask.skill}:{self.subtask.obj}{tgt}@{self.suite}/{self.task}{arm}{var}"

    def __repr__(self) -> str:
        # Written out so a spec without an arm start or variant keeps the repr (hence the demo-cache
        # digest, trainers.demo_cache_path) it had before those fields existed.
        arm = f", arm_start={self.arm_start!r}" if self.arm_start else ""
        var = f", variant={self.variant!r}" if self.variant else ""
        return (f"DemoSpec(suite={self.suite!r}, task={self.task!r}, subtask={self.subtask!r}, n={self.n!r}, "
                f"set_joints={self.set_joints!r}, max_steps={self.max_steps!r}{arm}{var})")


@dataclass
class Demos:
    """Flat arrays of (state, instruction, action) samples grouped in episodes."""

    states: np.ndarray  # (N, STATE_DIM) float32
    actions: np.ndarray  # (N, 7) float32, the expert's clean labels
    episode: np.ndarray  # (N,) int, episode index of each sample
    instructions: list[str]  # per episode
    skills: list[str]  # per episode
    spec_keys: list[str]  # per episode
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n_episodes(self) -> int:
        return len(self.instructions)

    def save(self, path: str | Path) -> Path:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(p, states=self.states, actions=self.actions, episode=self.episode,
                            instructions=np.array(self.instructions), skills=np.array(self.skills),
                            spec_keys=np.array(self.spec_keys), info=np.array(repr(self.info)))
        return p

    @classmethod
    def load(cls, path: str | Path) -> Demos:
        z = np.load(path, allow_pickle=False)
        import ast

        return cls(states=z["states"], actions=z["actions"], episode=z["episode"],
                   instructions=[str(s) for s in z["instructions"]], skills=[str(s) for s in z["skills"]],
                   spec_keys=[str(s) for s in z["spec_keys"]], info=ast.literal_eval(str(z["info"])))

    @classmethod
    def concat(cls, parts: Sequence[Demos]) -> Demos:
        offsets = np.cumsum([0] + [p.n_episodes for p in parts])
        return cls(
            states=np.concatenate([p.states for p in parts]).astype(np.float32),
            actions=np.concatenate([p.actions for p in parts]).astype(np.float32),
            episode=np.concatenate([p.episode + o for p, o in zip(parts, offsets[:-1], strict=True)]),
            instructions=[s for p in parts for s in p.instructions],
            skills=[s for p in parts for s in p.skills],
            spec_keys=[s for p in parts for s in p.spec_keys],
            info={"stats": {k: v for p in parts for k, v in p.info.get("stats", {}).items()}},
        )


@dataclass
class Episode:
    states: list[np.ndarray]
    actions: list[np.ndarray]
    success: bool
    steps: int


ExpertFactory = Callable[[Any], Any]


def default_expert(session: Any) -> Any:
    """The privileged scripted expert (ground truth) — only ever a demonstrator."""

    return PrivilegedExpert(session)


def set_joints(session: Any, joints: Sequence[tuple[str, float, float]], rng: np.random.Generator) -> None:
    """Write articulated joint values (drawer open, knob on) into the scene, then let it settle."""
    if not joints:
        return
    gt = session.ground_truth()
    model, data = gt["model"], gt["data"]
    for name, lo, hi in joints:
        data.qpos[model.joint(name).qposadr[0]] = rng.uniform(lo, hi)
        data.qvel[model.joint(name).dofadr[0]] = 0.0
    gt["sim"].forward()
    for _ in range(3):
        session.step(HOLD_OPEN)


ARM_START_STEPS = 60  # enough to cross the workspace at the servo's speed cap (~1.3 cm/step)


def drive_arm_to_start(session: Any, box: ArmBox | None, anchor: str, rng: np.random.Generator) -> None:
    """Move the hand (unrecorded) to a random top-down pose in ``box`` around ``anchor``'s perceived
    position, yaw within +-0.6 rad of LIBERO's start, hand open; then stop it there."""
    if not box:
        return

    obs = session.observe()
    ref = resolve_perceived(anchor, obs.perception)
    if ref is None:
        return
    lo, hi = np.asarray(box[0], float), np.asarray(box[1], float)
    goal = P.top_down_pose(ref.position + rng.uniform(lo, hi), yaw=float(rng.uniform(-0.6, 0.6)))
    ctx = P.MotionContext(obs)
    motion = P.move_to(ctx, goal, pos_tol=0.015, rot_tol=0.1, max_steps=ARM_START_STEPS)
    for a in motion:
        ctx.obs = session.step(a)
    for _ in range(3):
        session.step(HOLD_OPEN)


def prepare_start(session: Any, spec: DemoSpec, rng: np.random.Generator) -> None:
    """Put the scene and the arm in the state a spec's episodes start from (joints, then the arm)."""
    set_joints(session, spec.set_joints, rng)
    drive_arm_to_start(session, spec.arm_start, spec.subtask.obj, rng)


def rollout_expert(session: Any, expert: Any, subtask: Subtask, obs: Observation, g: Grounding, *,
                   noise: float, rng: np.random.Generator, max_steps: int) -> Episode:
    """One DART rollout: record (features, clean expert action), execute the noisy action."""
    expert.reset(subtask, obs)
    states, actions = [], []
    steps = 0
    for steps in range(1, max_steps + 1):
        a = expert.act(obs)
        if a is None:
            steps -= 1
            break
        a = np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0)
        states.append(state_features(obs, g))
        actions.append(a.astype(np.float32))
        executed = a.copy()
        if noise > 0:
            executed[:6] += rng.normal(scale=noise, size=6) * np.array([1, 1, 1, 0.5, 0.5, 0.5])
        obs = session.step(np.clip(executed, -1.0, 1.0))
    ok = bool(session.evaluate([subtask.predicate])[0].satisfied)
    return Episode(states, actions, ok, steps)


def collect(specs: Sequence[DemoSpec], *, seed: int, noise_levels: Sequence[float] = (0.0, 0.1, 0.2),
            expert_factory: ExpertFactory = default_expert, log: Callable[[str], None] = print,
            session_factory: Callable[[TaskSpec, int], Any] | None = None,
            on_spec: Callable[[DemoSpec, Demos], None] | None = None) -> dict[str, Demos]:
    """Collect ``spec.n`` successful demos per spec (one session per scene, reused), seeded per spec.

    Each spec draws from its own generator (seed, spec key), so its demos do not depend on which
    other specs were collected with it — a per-spec cache stays valid. Attempts that fail are
    discarded and counted; a spec gives up after 2·n + 2 attempts (or when its first 4 all fail, or the
    expert refuses it), so a skill the expert cannot do
    shows up as missing data (the log and the weight file's metadata say so) instead of a hang.
    """

    if session_factory is None:

        def session_factory(task: TaskSpec, s: int) -> Any:
            return create_session(task, seed=s)

    out: dict[str, Demos] = {}
    by_scene: dict[tuple[str, str], list[DemoSpec]] = {}
    for spec in specs:
        by_scene.setdefault((spec.suite, str(spec.task)), []).append(spec)
    t0 = time.monotonic()
    for (suite, task_name), scene_specs in by_scene.items():
        task = get_task(suite, int(task_name) if task_name.isdigit() else task_name)
        session = session_factory(task, seed)
        try:
            expert = expert_factory(session)
            n_init = int(getattr(session, "n_init_states", 0) or 0)
            for spec in scene_specs:
                out[spec.key] = _collect_spec(session, expert, spec, seed, n_init, noise_levels)
                st = out[spec.key].info["stats"][spec.key]
                if on_spec is not None:  # e.g. cache it now: a long collection keeps what it has done
                    on_spec(spec, out[spec.key])
                log(f"[demos] {spec.key}: kept {st['kept']}/{st['attempts']} "
                    f"({st['steps']} steps, {time.monotonic() - t0:.0f}s)")
        finally:
            session.close()
    return out


def spec_rng(seed: int, key: str) -> np.random.Generator:
    return np.random.default_rng([seed, zlib.crc32(key.encode())])


def _collect_spec(session: Any, expert: Any, spec: DemoSpec, seed: int, n_init: int,
                  noise_levels: Sequence[float]) -> Demos:
    rng = spec_rng(seed, spec.key)
    wordings = instructions_for(spec.subtask)
    needs_joint = spec.subtask.skill in ARTICULATED_SKILLS
    states: list[np.ndarray] = []
    actions: list[np.ndarray] = []
    episode: list[np.ndarray] = []
    instructions: list[str] = []
    st: dict[str, Any] = {"kept": 0, "attempts": 0, "steps": 0}
    for attempt in _attempts(spec.n):
        if st["kept"] >= spec.n:
            break
        if attempt >= 4 and st["kept"] == 0:  # four failures in a row from the start: the expert can't
            st["gave_up"] = "the expert failed the first 4 attempts"
            break
        st["attempts"] += 1
        obs = session.reset(**demo_start(attempt, int(rng.integers(2**31)), n_init))
        prepare_start(session, spec, rng)
        obs = session.observe()
        g = ground(spec.subtask, obs, needs_joint=needs_joint)
        noise = float(noise_levels[attempt % len(noise_levels)])
        try:
            ep = rollout_expert(session, expert, spec.subtask, obs, g, noise=noise, rng=rng,
                                max_steps=spec.max_steps)
        except OutOfCompetence as exc:  # the expert has no motion for it: no data, said so, not a crash
            st["refused"] = exc.message
            break
        st["steps"] += ep.steps
        if not ep.success or not ep.states:
            continue
        episode.append(np.full(len(ep.states), len(instructions)))
        states.extend(ep.states)
        actions.extend(ep.actions)
        instructions.append(wordings[int(rng.integers(len(wordings)))])
        st["kept"] += 1
    n_ep = len(instructions)
    return Demos(
        states=np.stack(states).astype(np.float32) if states else np.zeros((0, STATE_DIM), np.float32),
        actions=np.stack(actions).astype(np.float32) if actions else np.zeros((0, 7), np.float32),
        episode=np.concatenate(episode) if episode else np.zeros(0, dtype=np.int64),
        instructions=instructions, skills=[spec.subtask.skill] * n_ep, spec_keys=[spec.key] * n_ep,
        info={"stats": {spec.key: st}, "seed": seed, "noise_levels": list(noise_levels)},
    )


def _attempts(n: int) -> Iterator[int]:
    yield from range(2 * n + 2)
