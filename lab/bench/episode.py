"""``roboharness bench episode``: where a scripted agent's episode spends its time, against its physics.

A fixed set of dev-split episodes (core.split; roboharness_lh classes and LIBERO tasks, one lh task
twice in a row so that its second episode finds its scene built before) runs through a real MCP
client session against one in-process server, in a fresh data home, as one evaluation worker does
(filmed as the evaluation films the episodes it keeps: a 256 px frame every ``FILM_EVERY`` steps).
Measured for each episode, in the same process and right after it:

- every tool call: wall time at the client; where its handler spent it, by step phase
  (``core.phases``: policy inference, safety filter, simulator step, perception, goal check, render,
  recording, memory write; "other" is the rest of the handler);
- its physics: every action the episode sent to a simulator is replayed through the LIBERO env's own
  ``step`` from the same start (the raw step rate of those very actions);
- the bare scene build of its task (``sim.session.build_env``), once per task;
- its outcome fingerprint: a digest of every call's result (timings and random ids left out) and of
  every rollout in memory (robot states, actions, images), so two commits can be shown to run the same
  episodes to the same end (``python -m lab.bench.episode --compare A.json B.json``).

The machine is shared: compare the ratios of one run (a harness rate against the raw rate measured
beside it), not absolute figures across runs.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import re
import shutil
import statistics
import sys
import tempfile
import time
import weakref
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import anyio
import numpy as np

from core import phases
from core.split import sampled_seeds
from lab.eval.episode import run_episode_async
from lab.eval.run import FILM_EVERY
from lab.eval.stream import private_home
from lab.report import BenchReport
from server.mcp_app import RoboHarnessMCP
from server.services import build_context
from server.settings import Settings
from sim.recorded import FILM_SIZE
from sim.rendering import FastRenderer
from sim.session import SETTLE_STEPS, build_env
from sim.suites import get_task
from tools.catalog import build_registry
from tools.registry import Tool, ToolRegistry
from tools.sessions import LiberoBackend, SessionManager


@dataclass(frozen=True)
class EpisodeSpec:
    suite: str
    task: str
    seed: int


_DEV = sampled_seeds("dev", 2)
EPISODES: tuple[EpisodeSpec, ...] = (
    EpisodeSpec("roboharness_lh", "lh09_side_center_bowls", _DEV[0]),
    EpisodeSpec("roboharness_lh", "lh09_side_center_bowls", _DEV[1]),  # the same scene again: built or reused
    EpisodeSpec("roboharness_lh", "lh02_pan_stove", _DEV[0]),
    EpisodeSpec("roboharness_lh", "lh05_drawer_ketchup", _DEV[0]),
    EpisodeSpec("libero_goal", "put_the_bowl_on_the_plate", _DEV[0]),
    EpisodeSpec("libero_goal", "open_the_middle_drawer_of_the_cabinet", _DEV[0]),
)
QUICK: tuple[EpisodeSpec, ...] = (EpisodeSpec("libero_goal", "put_the_bowl_on_the_plate", _DEV[0]),)
STEPPING_TOOLS = ("run_policy", "execute_bridge", "hold_position")

# What an episode should cost against its physics (ratios measured in one run on one machine).
TARGET_STEP_RATE = 0.85  # run_policy and execute_bridge steps/s against the raw env.step rate
TARGET_START_VS_BUILD = 1.3  # start_session on a warm server against the bare scene build
TARGET_FIRST_VS_LATER = 2.0  # the first call of a tool against the median of its later calls
TARGET_EPISODE_VS_PHYSICS = 1.5  # a whole lh episode against its physics time

# Result fields that are wall-clock readings, and ids drawn at random: left out of the fingerprint.
_VOLATILE_KEYS = frozenset({"duration_s", "build_ms", "seconds", "t", "mean_duration_s", "time", "created_at"})
HOME_PREFIX = "roboharness-bench-episode-"
# ids drawn at random (bridge ids, session ids) and the run's temporary data home (films, rollouts are under it)
_RANDOM_IDS = re.compile(r"\b(br-[0-9a-f]{10}|[0-9a-f]{32}|[0-9a-f]{12})\b|" + HOME_PREFIX + r"[A-Za-z0-9_]+")


# ---- what the bench wraps around the server's parts ----------------------------------------------
class _LoggedSession:
    """A session that keeps every action it steps (clipped as the session clips it) and is closed by the
    bench, after the replay, instead of by end_session. Everything else is the wrapped session's."""

    def __init__(self, inner: Any, seed: int, init_state: int | None, reused: bool) -> None:
        self._inner = inner
        self.start = (seed, init_state)
        self.reused = reused  # its env had served an earlier session of this process
        self.actions: list[np.ndarray] = []
        self.ended = False

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    @property
    def instruction(self) -> str:
        return self._inner.instruction

    def step(self, action: np.ndarray) -> Any:
        obs = self._inner.step(action)
        self.actions.append(np.clip(np.asarray(action, dtype=float).reshape(-1), -1.0, 1.0))
        return obs

    def close(self) -> None:
        self.ended = True

    def replay_raw(self) -> tuple[int, float]:
        """Reset to the episode's start and step the LIBERO env directly with the logged actions:
        (steps, seconds of env.step alone)."""
        seed, init_state = self.start
        self._inner.reset(seed=seed, init_state=init_state)
        env = self._inner.ground_truth()["env"]
        t0 = time.perf_counter()
        for a in self.actions:
            env.step(a)
        return len(self.actions), time.perf_counter() - t0

    def release(self) -> None:
        self._inner.close()


class _LoggingBackend(LiberoBackend):
    def __init__(self) -> None:
        self.created: list[_LoggedSession] = []
        self._envs: weakref.WeakSet[Any] = weakref.WeakSet()  # every env a session of this process ran on

    def create(self, task: Any, seed: int, init_state: int | None, perturbation: Any, session_id: str) -> Any:
        inner = super().create(task, seed, init_state, perturbation, session_id)
        env = inner.ground_truth()["env"]
        logged = _LoggedSession(inner, seed, init_state, reused=env in self._envs)
        self._envs.add(env)
        self.created.append(logged)
        return logged


@dataclass
class _Call:
    tool: str
    seconds: float  # the handler's wall time
    phases: dict[str, tuple[float, int]]


def _timed_registry(calls: list[_Call]) -> ToolRegistry:
    """The product's registry with each handler timed, its phases taken as the difference of the totals."""

    def timed(t: Tool) -> Tool:
        def handler(inp: Any, ctx: Any) -> Any:
            before = phases.totals()
            t0 = time.perf_counter()
            try:
                return t.handler(inp, ctx)
            finally:
                calls.append(_Call(t.name, time.perf_counter() - t0, phases.since(before)))

        return replace(t, handler=handler)

    return ToolRegistry(timed(t) for t in build_registry())


@contextlib.contextmanager
def _fresh_home() -> Iterator[Path]:
    home = Path(tempfile.mkdtemp(prefix=HOME_PREFIX))
    try:
        with private_home(home):
            yield home
    finally:
        shutil.rmtree(home, ignore_errors=True)


# ---- the outcome fingerprint ---------------------------------------------------------------------
def _canonical(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in sorted(value.items()) if k not in _VOLATILE_KEYS}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, str):
        return _RANDOM_IDS.sub("<id>", value)
    return value


def _digest(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _memory_digests(memory: Any, after_id: int) -> tuple[list[str], int]:
    """One digest per rollout stored after ``after_id`` (its outcome, context, and every node's state,
    extras and image); and the last id seen."""
    out, last = [], after_id
    for info in sorted(memory.list_trajectories(limit=100_000), key=lambda t: t.id):
        if info.id <= after_id:
            continue
        traj, nodes = memory.get_trajectory(info.id)
        h = hashlib.sha256(json.dumps(_canonical({
            "policy": traj.policy, "instruction": traj.instruction, "skill": traj.skill, "success": traj.success,
            "context": traj.context, "is_bridge": traj.is_bridge, "n_nodes": traj.n_nodes}), sort_keys=True).encode())
        for n in nodes:
            h.update(np.asarray(n.robot_state, dtype=np.float64).tobytes())
            h.update(json.dumps(_canonical(n.extra), sort_keys=True).encode())
            if n.has_image:
                image = memory.get_image(n.id)
                h.update(b"" if image is None else np.ascontiguousarray(image).tobytes())
        out.append(h.hexdigest()[:16])
        last = traj.id
    return out, last


# ---- one episode ---------------------------------------------------------------------------------
@dataclass
class EpisodeRun:
    spec: EpisodeSpec
    success: bool
    progress: float
    wall_s: float
    calls: list[dict[str, Any]]
    env_steps: int  # every env.step the episode took: the tools' steps and each reset's settling steps
    raw_s_per_step: float
    built_scene: bool  # whether start_session built the scene (else it reused one)
    fingerprint: dict[str, Any] = field(default_factory=dict)

    @property
    def physics_s(self) -> float:
        return self.env_steps * self.raw_s_per_step

    def to_dict(self) -> dict[str, Any]:
        return {"suite": self.spec.suite, "task": self.spec.task, "seed": self.spec.seed, "success": self.success,
                "progress": self.progress, "wall_s": self.wall_s, "env_steps": self.env_steps,
                "raw_s_per_step": self.raw_s_per_step, "physics_s": self.physics_s, "built_scene": self.built_scene,
                "calls": self.calls, "fingerprint": self.fingerprint}


def _pair(trace: list[dict[str, Any]], handled: list[_Call]) -> list[dict[str, Any]]:
    """Each client-side call with its handler's timing (calls answered from a cache have none)."""
    out, k = [], 0
    for entry in trace:
        row: dict[str, Any] = {"tool": entry["tool"], "seconds": float(entry["seconds"]),
                               "steps": int((entry.get("result") or {}).get("steps")
                                            or (entry.get("result") or {}).get("steps_taken") or 0)}
        if k < len(handled) and handled[k].tool == entry["tool"]:
            row["handler_s"] = handled[k].seconds
            row["phases"] = {name: list(v) for name, v in handled[k].phases.items()}
            k += 1
        out.append(row)
    return out


def _run_episode(spec: EpisodeSpec, server: Any, backend: _LoggingBackend, handled: list[_Call],
                 out: Path, memory_seen: int) -> tuple[EpisodeRun, int]:
    backend.created.clear()
    handled.clear()
    episode_dir = out / f"{spec.task}-seed{spec.seed}"

    async def main() -> Any:
        # filmed as an evaluation films the episodes it keeps: the frames are part of what an episode costs
        return await run_episode_async(spec.suite, spec.task, spec.seed, server=server, out_dir=episode_dir,
                                       record_video=True, record_every=FILM_EVERY)

    t0 = time.perf_counter()
    report = anyio.run(main)
    wall = time.perf_counter() - t0
    trace = json.loads((episode_dir / "trace.json").read_text())["calls"]
    calls = _pair(trace, handled)
    steps = seconds = 0.0
    resets = 0
    try:
        for logged in backend.created:
            n, s = logged.replay_raw()
            steps, seconds, resets = steps + n, seconds + s, resets + 1
    finally:
        for logged in backend.created:
            logged.release()
    memory = server.context.service("memory")
    rollouts, memory_seen = _memory_digests(memory, memory_seen)
    fingerprint: dict[str, Any] = {
        "calls": [_digest([e["tool"], _canonical(e.get("arguments")), _canonical(e.get("result")),
                           _canonical(e.get("error"))]) for e in trace],
        "rollouts": rollouts}
    fingerprint["episode"] = _digest([fingerprint["calls"], rollouts, report.success, report.progress])
    run = EpisodeRun(spec=spec, success=bool(report.success), progress=float(report.progress or 0.0), wall_s=wall,
                     calls=calls, env_steps=int(steps) + resets * SETTLE_STEPS,
                     raw_s_per_step=seconds / steps if steps else float("nan"),
                     built_scene=bool(backend.created) and not backend.created[0].reused, fingerprint=fingerprint)
    return run, memory_seen


def _scene_build_s(task: Any) -> tuple[float, float]:
    """Seconds to build the task's bare env, and then to draw its first film frame (the GL upload of the
    scene's meshes and textures, which a filmed session pays at its start)."""
    t0 = time.perf_counter()
    env = build_env(task)
    seconds = time.perf_counter() - t0
    renderer = None
    try:
        env.reset()
        renderer = FastRenderer(env.sim.model._model)
        t1 = time.perf_counter()
        renderer.render(env.sim.data._data, "agentview", FILM_SIZE)
        frame = time.perf_counter() - t1
    finally:
        with contextlib.suppress(Exception):
            if renderer is not None:
                renderer.close()
            env.close()
    return seconds, frame


# ---- the figures ---------------------------------------------------------------------------------
def _rate_rows(runs: list[EpisodeRun]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    figures: dict[str, Any] = {}
    steps_all = sum(r.env_steps for r in runs)
    raw = sum(r.physics_s for r in runs) / steps_all if steps_all else float("nan")
    figures["raw_steps_per_s"] = 1.0 / raw
    for tool in STEPPING_TOOLS:
        cs = [(c, r) for r in runs for c in r.calls if c["tool"] == tool and c["steps"] > 0]
        if not cs:
            continue
        steps = sum(c["steps"] for c, _ in cs)
        secs = sum(c["seconds"] for c, _ in cs)
        raw_same = sum(c["steps"] * r.raw_s_per_step for c, r in cs)  # the raw time of these very steps
        ratio = raw_same / secs
        figures[f"{tool}_steps_per_s"] = steps / secs
        figures[f"{tool}_vs_raw"] = ratio
        rows.append({"what": f"{tool}: steps/s against raw env.step on the same actions",
                     "figure": f"{steps / secs:.1f} vs {steps / raw_same:.1f} ({steps} steps, {len(cs)} calls)",
                     "ratio": ratio, "target": f">= {TARGET_STEP_RATE}",
                     "met": "yes" if ratio >= TARGET_STEP_RATE else "no"})
        film = sum((c.get("phases") or {}).get("film", (0.0, 0))[0] for c, _ in cs)
        if film > 0:  # the frames drawn for the video only: what the call costs unfilmed, from the same run
            unfilmed = raw_same / (secs - film)
            figures[f"{tool}_unfilmed_vs_raw"] = unfilmed
            rows.append({"what": f"{tool} less its film frames (their timed cost subtracted): steps/s against raw",
                         "figure": f"{steps / (secs - film):.1f} vs {steps / raw_same:.1f}", "ratio": unfilmed,
                         "target": f">= {TARGET_STEP_RATE}", "met": "yes" if unfilmed >= TARGET_STEP_RATE else "no"})
        share = _phase_share(c for c, _ in cs)
        figures[f"{tool}_phases"] = share
        rows.append({"what": f"{tool}: where the time goes (share of the call)",
                     "figure": ", ".join(f"{k} {v:.1%}" for k, v in share.items()), "ratio": "", "target": "",
                     "met": ""})
    return rows, figures


def _phase_share(calls: Any) -> dict[str, float]:
    total = 0.0
    acc: dict[str, float] = {}
    for c in calls:
        total += c["seconds"]
        for name, (secs, _) in (c.get("phases") or {}).items():
            acc[name] = acc.get(name, 0.0) + secs
    acc = {k: v for k, v in acc.items() if k in phases.PHASES}
    out = {k: acc[k] / total for k in phases.PHASES if k in acc}
    out["other"] = max(0.0, 1.0 - sum(out.values()))
    return out


def _start_rows(runs: list[EpisodeRun], builds: dict[str, tuple[float, float]]
                ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """``builds``: each task's (bare build, first film frame) seconds, from ``_scene_build_s``."""
    rows, figures = [], {}
    for kind, chosen in (("built", [r for r in runs[1:] if r.built_scene]),
                         ("reused", [r for r in runs if not r.built_scene])):
        pairs = [(next(c["seconds"] for c in r.calls if c["tool"] == "start_session"), builds[r.spec.task])
                 for r in chosen if r.spec.task in builds]
        if not pairs:
            continue
        start = statistics.median(s for s, _ in pairs)
        ratio = statistics.median(s / b for s, (b, _) in pairs)
        figures[f"start_session_{kind}_vs_build"] = ratio
        rows.append({"what": f"start_session, warm server, scene {kind} ({len(pairs)} episodes)",
                     "figure": f"{start:.2f} s vs bare build {statistics.median(b for _, (b, _) in pairs):.2f} s",
                     "ratio": ratio, "target": f"<= {TARGET_START_VS_BUILD}" if kind == "built" else "",
                     "met": ("yes" if ratio <= TARGET_START_VS_BUILD else "no") if kind == "built" else ""})
        if kind == "built":  # a filmed start draws its first frame: the same build with that frame drawn
            filmed = statistics.median(s / (b + f) for s, (b, f) in pairs)
            figures["start_session_built_vs_build_and_frame"] = filmed
            rows.append({"what": "start_session, warm server, scene built, against the bare build and its first "
                                 "film frame",
                         "figure": f"{start:.2f} s vs {statistics.median(b + f for _, (b, f) in pairs):.2f} s "
                                   f"(first frame {statistics.median(f for _, (_, f) in pairs):.2f} s)",
                         "ratio": filmed, "target": f"<= {TARGET_START_VS_BUILD}",
                         "met": "yes" if filmed <= TARGET_START_VS_BUILD else "no"})
    return rows, figures


def _first_call_rows(runs: list[EpisodeRun]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The first call of each tool in the server process against the median of its later calls; tools
    whose later calls run on other inputs (start_session builds other scenes) are compared too, which is
    the user's view."""
    by_tool: dict[str, list[float]] = {}
    for r in runs:
        for c in r.calls:
            by_tool.setdefault(c["tool"], []).append(c["seconds"])
    rows, figures, worst = [], {}, None
    for tool, secs in by_tool.items():
        if len(secs) < 2:
            continue
        later = statistics.median(secs[1:])
        ratio = secs[0] / later if later > 0 else float("inf")
        figures[tool] = {"first_s": secs[0], "later_median_s": later, "ratio": ratio, "calls": len(secs)}
        if secs[0] > 0.05 and (worst is None or ratio > worst[1]):  # a first call under 50 ms is nothing to wait on
            worst = (tool, ratio)
        if secs[0] > 0.05 and ratio > TARGET_FIRST_VS_LATER:
            rows.append({"what": f"first {tool} of the process against its later calls",
                         "figure": f"{secs[0]:.2f} s vs {later:.3f} s ({len(secs)} calls)", "ratio": ratio,
                         "target": f"<= {TARGET_FIRST_VS_LATER}", "met": "no"})
    if worst is not None and not rows:
        tool, ratio = worst
        rows.append({"what": f"first call of any tool against its later calls (worst: {tool})",
                     "figure": f"{figures[tool]['first_s']:.2f} s vs {figures[tool]['later_median_s']:.3f} s",
                     "ratio": ratio, "target": f"<= {TARGET_FIRST_VS_LATER}", "met": "yes"})
    return rows, {"first_calls": figures}


def _episode_rows(runs: list[EpisodeRun]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    rows = []
    for r in runs:
        ratio = r.wall_s / r.physics_s
        lh = r.spec.suite == "roboharness_lh"
        rows.append({"what": f"episode {r.spec.task} seed {r.spec.seed} ({'built' if r.built_scene else 'reused'} "
                             f"scene; {'success' if r.success else 'failure'})",
                     "figure": f"{r.wall_s:.1f} s vs physics {r.physics_s:.1f} s ({r.env_steps} steps)",
                     "ratio": ratio, "target": f"<= {TARGET_EPISODE_VS_PHYSICS}" if lh else "",
                     "met": ("yes" if ratio <= TARGET_EPISODE_VS_PHYSICS else "no") if lh else ""})
    return rows, {}


def run(quick: bool = False) -> BenchReport:
    """Repeat with ``roboharness bench episode [--quick]`` (the full set takes about ten minutes here)."""
    specs = QUICK if quick else EPISODES
    handled: list[_Call] = []
    backend = _LoggingBackend()
    runs: list[EpisodeRun] = []
    builds: dict[str, tuple[float, float]] = {}
    was_enabled = phases.enabled()
    phases.reset()
    phases.enable()
    try:
        with _fresh_home() as home:
            settings = Settings()
            sessions = SessionManager(settings.max_sessions, settings.idle_timeout_s,
                                      busy_wait_s=settings.busy_wait_s, libero=backend)
            t0 = time.perf_counter()
            context = build_context(settings, {"sessions": lambda: sessions})
            server = RoboHarnessMCP(_timed_registry(handled), context, log_level=settings.log_level)
            server_build_s = time.perf_counter() - t0
            warm: dict[str, Any] = {}
            with contextlib.suppress(KeyError):  # a server without a warm-up is ready when built
                started = context.service("warm_up")
                started.wait(600)
                warm = dict(started.report)
            server_ready_s = time.perf_counter() - t0
            memory_seen = 0
            for spec in specs:
                run_, memory_seen = _run_episode(spec, server, backend, handled, home / "episodes", memory_seen)
                runs.append(run_)
                if spec.task not in builds:
                    builds[spec.task] = _scene_build_s(get_task(spec.suite, spec.task))
                print(f"[bench episode] {spec.task} seed {spec.seed}: {run_.wall_s:.1f} s, "
                      f"{run_.env_steps} steps, {'success' if run_.success else 'failure'}", file=sys.stderr)
            sessions.close_all()
    finally:
        if not was_enabled:
            phases.disable()
    rows: list[dict[str, Any]] = []
    figures: dict[str, Any] = {"server_build_s": server_build_s, "server_ready_s": server_ready_s,
                               "warm_up": warm, "scene_build_s": {t: b for t, (b, _) in builds.items()},
                               "first_frame_s": {t: f for t, (_, f) in builds.items()},
                               "episodes": [r.to_dict() for r in runs]}
    for part in (_rate_rows(runs), _start_rows(runs, builds), _first_call_rows(runs), _episode_rows(runs)):
        rows += part[0]
        figures.update(part[1])
    notes = [f"episodes (dev split): {', '.join(f'{s.task} seed {s.seed}' for s in specs)}; one in-process "
             "server, fresh data home, MCP client session (lab.eval.episode)",
             f"server ready {server_ready_s:.1f} s after it was built (its background warm-up: "
             f"{json.dumps(warm) if warm else 'none'}); the episodes start then",
             "raw env.step: the episode's own actions replayed through the LIBERO env from the same start, "
             "right after it; physics time = env steps (tools' steps + each reset's settling) x raw s/step",
             f"load average at the end: {', '.join(f'{x:.1f}' for x in os.getloadavg())} on {os.cpu_count()} cores "
             "(a shared machine: compare ratios of one run)"]
    unmet = [r["what"] for r in rows if r.get("met") == "no"]
    if unmet:
        notes.append("targets NOT met: " + "; ".join(unmet))
    return BenchReport("episode", figures, rows, notes)


def compare(a: Path, b: Path) -> list[str]:
    """Where two runs of this benchmark (bench-results/episode.json at two commits) differ in outcome:
    empty when every episode made the same calls with the same results and stored the same rollouts."""
    ea = json.loads(Path(a).read_text())["figures"]["episodes"]
    eb = json.loads(Path(b).read_text())["figures"]["episodes"]
    diffs = []
    for x, y in zip(ea, eb, strict=False):
        name = f"{x['task']} seed {x['seed']}"
        if (x["task"], x["seed"]) != (y["task"], y["seed"]):
            diffs.append(f"episode lists differ: {name} vs {y['task']} seed {y['seed']}")
            continue
        fx, fy = x["fingerprint"], y["fingerprint"]
        if fx["episode"] == fy["episode"]:
            continue
        first = next((k for k, (p, q) in enumerate(zip(fx["calls"], fy["calls"], strict=False)) if p != q), None)
        if first is not None or len(fx["calls"]) != len(fy["calls"]):
            at = first if first is not None else min(len(fx["calls"]), len(fy["calls"]))
            diffs.append(
                f"{name}: calls differ from call {at} ({x['calls'][at]['tool'] if at < len(x['calls']) else 'end'})"
            )
        elif fx["rollouts"] != fy["rollouts"]:
            k = next((k for k, (p, q) in enumerate(zip(fx["rollouts"], fy["rollouts"], strict=False)) if p != q),
                     min(len(fx["rollouts"]), len(fy["rollouts"])))
            diffs.append(f"{name}: stored rollout {k} differs")
        else:
            diffs.append(f"{name}: outcome differs (success {x['success']} vs {y['success']})")
    if len(ea) != len(eb):
        diffs.append(f"{len(ea)} vs {len(eb)} episodes")
    return diffs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="compare the outcome fingerprints of two `bench episode` runs")
    parser.add_argument("--compare", nargs=2, metavar=("A", "B"), required=True, help="two episode.json files")
    args = parser.parse_args(argv)
    diffs = compare(Path(args.compare[0]), Path(args.compare[1]))
    print("\n".join(diffs) if diffs else "same outcomes: every call's result and every stored rollout identical")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
