"""The episode-level learning curve of issue 8: passes over a stream of ``roboharness_lh`` episodes,
run by the scripted agent over a real MCP client session, from a deliberately bad setting, with
evolution on vs off vs the well-configured reference, on the same seeds.

The bad setting (applied in the off and on arms; the reference keeps the shipped configuration):

- **mis-set parameter**: TAMP's grasp height for the black bowl, ``tamp.grasp_z_offset.akita_black_bowl``,
  is +0.02 m: the hand closes above the rim (probed on lh07: +0.02 and +0.015 miss, +0.01 and 0 grasp).
- **missing object type**: ``cream_cheese`` is withdrawn from the TAMP domain (the versioned overlay's
  ``withdrawn`` list), so TAMP refuses the cream cheese before acting, as it does any unknown type.
  Memory holds three demonstrations of the cream cheese by the privileged expert (libero_goal,
  recorded like every demonstration the learned policies are trained on), which is what the
  PDDLLM-like extension learns the type's grasp from.
- **unfamiliar object**: the ramekin (lh09) is in no shipped domain. Memory holds three expert
  demonstrations of it (lh09, seeds 500-502), so the on arm can learn it as a new TAMP type; the
  reference (shipped configuration, no evolution) cannot. The wine bottle (lh07) has no
  demonstration (the expert fails it too, lab/train/recipes.py): the on arm can add it only
  from its perceived shape, and TAMP then lays it in the rack (a fixture it knows).

The agent's library is TAMP alone (``only_policy="tamp"``): the bad settings are TAMP's, and the
learned policies, trained in the libero_goal layout, fail the lh layouts — rerouting to
them would only add minutes of failing rollouts per subtask. Each arm runs in a private
ROBOHARNESS_HOME (its own memory copy, parameters, overlay, cards, evolution log), so arms do not
leak into each other or into the user's data. One agent serves a whole arm (its failure counts
persist across episodes, as an LLM agent's working memory of a session would); memory persists
on disk across episodes in every arm.

Scores come from the simulator only, read from the in-process server after each episode (the agent
has no goal tool): the class's stage progress (fraction of stages whose BDDL predicates hold) and
full success.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import anyio

from agent.client import HarnessClient, Trace, connect
from agent.scripted import AgentConfig, ScriptedAgent
from core.params import open_default_params
from lab.eval.episode import score
from lab.seed import SeedItem, run_seed_rollouts
from memory_store import open_default_store
from tools.evolution.tamp_overlay import open_overlay

ARMS = ("reference", "off", "on")
BAD_GRASP = ("tamp.grasp_z_offset.akita_black_bowl", 0.02)
WITHDRAWN = ("cream_cheese",)
SUITE = "roboharness_lh"
VALIDATION_SEEDS = (900, 901, 902, 903, 904, 905)  # dev split: evolution is tuning, validated on dev only


@dataclass(frozen=True)
class StreamEpisode:
    task: str
    seed: int


FULL_STREAM = (StreamEpisode("lh07_stove_bowl_wine", 0), StreamEpisode("lh09_side_center_bowls", 0),
               StreamEpisode("lh07_stove_bowl_wine", 1), StreamEpisode("lh09_side_center_bowls", 1))
QUICK_STREAM = (StreamEpisode("lh07_stove_bowl_wine", 0),)

Log = Callable[[str], None]


@contextmanager
def private_home(home: Path) -> Iterator[Path]:
    """ROBOHARNESS_HOME = ``home`` inside the block (memory overrides removed), restored after."""
    saved = {k: os.environ.get(k) for k in ("ROBOHARNESS_HOME", "ROBOHARNESS_MEMORY_DB", "ROBOHARNESS_MEMORY_URL")}
    os.environ["ROBOHARNESS_HOME"] = str(home)
    os.environ.pop("ROBOHARNESS_MEMORY_DB", None)
    os.environ.pop("ROBOHARNESS_MEMORY_URL", None)
    try:
        yield home
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


DEMO_SEEDS = (500, 501, 502)  # lh layouts for the ramekin demonstrations: not stream, not validation seeds


def seed_demonstrations(home: Path, log: Log) -> dict[str, int]:
    """The memory every arm starts from: expert demonstrations of the cream cheese (libero_goal, its
    init states 0-2) and of the ramekin (lh09, DEMO_SEEDS) — demonstrations, as recorded for training."""

    cheese = SeedItem("libero_goal", "put_the_cream_cheese_in_the_bowl", "pick_place_on", "cream_cheese_1",
                      "akita_black_bowl_1", "put the cream cheese in the bowl", 300)
    ramekin = SeedItem(SUITE, "lh09_side_center_bowls", "pick_place_on", "glazed_rim_porcelain_ramekin_1",
                       "flat_stove_1_cook_region", "put the ramekin on the stove", 300)
    with private_home(home):
        store = open_default_store()
        try:
            counts = run_seed_rollouts(store, plan=(cheese,), init_states=(0, 1, 2), policies=(), log=log)
            for seed in DEMO_SEEDS:  # lh tasks have no init-state files: one layout per seed
                more = run_seed_rollouts(store, plan=(ramekin,), init_states=(None,), policies=(), seed=seed, log=log)
                counts = {k: counts.get(k, 0) + v for k, v in more.items()}
            return counts
        finally:
            store.close()


def configure_arm(home: Path, arm: str) -> dict[str, Any]:
    """Apply the arm's starting configuration in its private home; returns what was set."""

    if arm not in ARMS:
        raise ValueError(f"unknown arm {arm!r}: one of {', '.join(ARMS)}")
    with private_home(home):
        if arm == "reference":
            return {"setting": "shipped"}
        name, value = BAD_GRASP
        open_default_params().set(name, value, f"evolution stream ({arm} arm): deliberately mis-set")
        ov = open_overlay()
        ov.update(
            lambda state: {**state, "withdrawn": list(WITHDRAWN)}, f"evolution stream ({arm} arm): types withdrawn"
        )
        return {"setting": "bad", name: value, "withdrawn": list(WITHDRAWN)}


async def _run_arm(arm: str, stream: tuple[StreamEpisode, ...], passes: int, log: Log,
                   validation_seeds: tuple[int, ...]) -> dict[str, Any]:
    from server.main import build_mcp
    from server.settings import Settings

    config = AgentConfig(only_policy="tamp", use_bridge=False, use_evolution=arm == "on", max_steps=300,
                         validation_seeds=validation_seeds)
    trace = Trace(seed=0, meta={"bench": "evolution stream", "arm": arm, "config": config.__dict__})
    episodes: list[dict[str, Any]] = []
    # The server picks its validation seeds (its dev split); the arm sets only how many.
    server = build_mcp(Settings(validation_episodes=max(2, len(validation_seeds))))
    async with connect("memory", server=server) as mcp_client:
        client = HarnessClient(mcp_client, trace)
        agent = ScriptedAgent(client, config, log=lambda m: log(f"  [{arm}] {m}"))
        for k in range(passes):
            for ep in stream:
                t0 = time.perf_counter()
                n_changes = len(agent.evolution)
                report = await agent.run_episode(SUITE, ep.task, ep.seed)
                if report.session_id is not None:
                    score(report, server)
                    await client.call("end_session", {"session_id": report.session_id}, note="free the simulator")
                subtasks = [{"instruction": s.instruction, "policy": s.policy, "success": s.success,
                             "attempts": [a.get("failure_reason") or a.get("error") or "ok" for a in s.attempts]}
                            for s in report.subtasks]
                episodes.append({"arm": arm, "pass": k + 1, "task": ep.task, "seed": ep.seed,
                                 "success": bool(report.success), "progress": float(report.progress or 0.0),
                                 "error": report.error, "subtasks": subtasks,
                                 "changes_in_episode": [c.get("id") for c in agent.evolution[n_changes:]],
                                 "seconds": round(time.perf_counter() - t0, 1)})
                log(f"[{arm}] pass {k + 1} {ep.task} seed {ep.seed}: progress {report.progress:.2f} "
                    f"success {report.success} ({episodes[-1]['seconds']} s)")
        logged = await client.call("list_evolution_changes", {}, note="the arm's full evolution log")
    return {"episodes": episodes, "changes": logged["changes"], "declined": list(agent.evolver.declined)}


def run_arm(arm: str, home: Path, stream: tuple[StreamEpisode, ...], passes: int, log: Log,
            validation_seeds: tuple[int, ...]) -> dict[str, Any]:
    """Configure and run one arm in ``home`` (which must hold the seeded memory)."""
    setting = configure_arm(home, arm)
    with private_home(home):
        out = anyio.run(_run_arm, arm, stream, passes, log, validation_seeds)
    return {"setting": setting, **out}


def summarise_change(c: dict[str, Any]) -> dict[str, Any]:
    """One evolution log entry as a flat row: what, kept or not, and its paired test."""
    v = c.get("validation") or {}
    ch = c.get("change") or {}
    return {"id": c.get("id"), "mechanism": c.get("mechanism"), "target": c.get("target"),
            "status": c.get("status"), "from": ch.get("from"), "to": ch.get("to"),
            "test": v.get("test"), "n_pairs": v.get("n_pairs"), "before": v.get("success_before"),
            "after": v.get("success_after"), "improved_pairs": v.get("improved_pairs"),
            "worsened_pairs": v.get("worsened_pairs"),
            "p_value": round(float(v["p_value"]), 4) if v.get("p_value") is not None else None,
            "reason": c.get("reason")}


def run_stream(quick: bool = False, arms: tuple[str, ...] = ARMS, passes: int = 3, log: Log = print,
               keep_dir: Path | None = None, validation_seeds: tuple[int, ...] | None = None) -> dict[str, Any]:
    """All arms on the same stream and seeds; returns curves, episodes and every proposed update.
    Validation: 6 paired seeds in the full run (a 6/6 improvement has exact McNemar p = 0.031), 2 in quick."""
    stream = QUICK_STREAM if quick else FULL_STREAM
    validation_seeds = validation_seeds or (VALIDATION_SEEDS[:2] if quick else VALIDATION_SEEDS)
    root = Path(tempfile.mkdtemp(prefix="rh-evolution-stream-", dir=keep_dir))
    t0 = time.perf_counter()
    try:
        base = root / "base"
        base.mkdir()
        seeded = seed_demonstrations(base, log)
        results: dict[str, Any] = {}
        for arm in arms:
            home = root / arm
            shutil.copytree(base, home)
            results[arm] = run_arm(arm, home, stream, passes, log, validation_seeds)
    finally:
        if keep_dir is None:
            shutil.rmtree(root, ignore_errors=True)
    curves: dict[str, dict[str, list[float]]] = {}
    for arm, r in results.items():
        eps = r["episodes"]
        by_pass = [[e for e in eps if e["pass"] == k + 1] for k in range(passes)]
        curves[arm] = {
            "progress": [round(sum(e["progress"] for e in p) / len(p), 4) for p in by_pass],
            "success": [round(sum(e["success"] for e in p) / len(p), 4) for p in by_pass],
            "subtask_success": [round(_subtask_rate(p), 4) for p in by_pass],
        }
    return {"stream": [e.__dict__ for e in stream], "passes": passes, "seeded_memory": seeded,
            "validation_seeds": list(validation_seeds),
            "curves": curves, "arms": results, "seconds": round(time.perf_counter() - t0, 1)}


def _subtask_rate(episodes: list[dict[str, Any]]) -> float:
    subs = [s for e in episodes for s in e["subtasks"]]
    return sum(s["success"] for s in subs) / len(subs) if subs else 0.0
