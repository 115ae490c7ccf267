"""The handoff benchmark in real LIBERO sessions (issue 7): does the bridge close a real A → B gap?

For an ordered pair (policy A on subtask 1, then policy B on subtask 2) in one task, and for each
evaluation seed (a LIBERO initial state), B's subtask success is measured under four conditions,
each starting from a fresh ``reset`` and a fresh run of A (deterministic given the seed):

- ``direct``   — B starts from A's terminal state;
- ``bridged``  — the Memory Bridge (paper estimator) moves the arm first;
- ``nearest``  — the bridge with the plain nearest-memory-state target (no progress model);
- ``default``  — B starts from its own default start: the arm servoed back to the episode's initial
  grip-site pose with the hand open (what B's training/demonstrations started from).

B's memory bank is B's own successful rollouts of subtask 2 from its default start, recorded on
seeds disjoint from the evaluation seeds. Success is the simulator's goal predicate (run_policy).
Intervals are Wilson 95% intervals.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.bench import BenchReport
from core.stats import wilson
from sim.subtasks import Subtask


@dataclass(frozen=True)
class HandoffPair:
    suite: str
    task: str
    first: Subtask
    first_policy: str
    second: Subtask
    second_policy: str
    check_after_home: str = ""  # a predicate A achieved that going home must not undo (logged)

    @property
    def label(self) -> str:
        return f"{self.first_policy}:{self.first.skill} -> {self.second_policy}:{self.second.skill}"


DEFAULT_PAIRS: tuple[HandoffPair, ...] = (
    HandoffPair("libero_goal", "open_the_top_drawer_and_put_the_bowl_inside",
                # TAMP has no drawer model; the drawer opener is a learned policy (bc_articulated) once its
                # weights ship. Until then the privileged expert stands in to produce A's terminal state.
                Subtask("open", "wooden_cabinet_1_top_region", None, "open the top drawer of the cabinet"),
                "privileged_expert",
                Subtask("pick_place_in", "akita_black_bowl_1", "wooden_cabinet_1_top_region",
                        "put the black bowl in the top drawer of the cabinet"), "tamp",
                "(Open wooden_cabinet_1_top_region)"),
)


def default_loader(name: str, session: Any) -> Any:
    """Agent-facing policies from the registry; ``privileged_expert`` only as a stand-in for the
    FIRST policy of a pair (it produces A's terminal state; it is never the policy measured)."""
    if name == "privileged_expert":
        from policies.expert import PrivilegedExpert

        return PrivilegedExpert(session)
    from policies.registry import load_policy

    return load_policy(name)


def _go_home(session: Any, home: np.ndarray, max_steps: int = 200) -> None:
    """Servo the grip site back to the episode's initial pose, hand open (B's default start)."""
    from policies.primitives import MotionContext, MotionExecutor, Pose, move_through, set_gripper
    from policies.safety import SafetyFilter

    obs = session.observe()
    ctx = MotionContext(obs)
    start = Pose(home[7:10].copy(), home[10:14].copy())
    up = Pose(np.array([obs.robot_state[7], obs.robot_state[8], max(obs.robot_state[9], home[9])]), start.quat)

    def motion():  # type: ignore[no-untyped-def]
        yield from set_gripper(ctx, close=False, steps=10)
        return (yield from move_through(ctx, [up, start], final_tol=0.01))

    ex = MotionExecutor(ctx, motion())
    safety = SafetyFilter()
    for _ in range(max_steps):
        a = ex.act(obs)
        if a is None:
            break
        obs = session.step(safety.filter(a, obs.robot_state))


def run_handoff(pair: HandoffPair, *, seeds: int = 20, memory_seeds: int = 6, seed_offset: int = 0,
                load_policy: Callable[[str, Any], Any] | None = None, max_steps: int = 400,
                log: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """Measure one pair; returns one row per condition."""
    if pair.second_policy == "privileged_expert":
        from core.errors import InvalidInput

        raise InvalidInput("the measured (second) policy must be an agent-facing policy, not the privileged expert",
                           field="second_policy")
    from memory_store.bridge import BridgeConfig, build_distribution, select_target
    from memory_store.bridge_exec import execute_plan
    from memory_store.bridge_memory import anchors_from_store
    from memory_store.db import MemoryStore
    from memory_store.encoders import SceneCNNEncoder, shared_text_encoder
    from policies.runner import run_policy
    from sim.session import create_session
    from sim.suites import get_task

    if load_policy is None:
        load_policy = default_loader
    session = create_session(get_task(pair.suite, pair.task), seed=0, init_state=0)
    tmp = Path(tempfile.mkdtemp(prefix="handoff-"))
    store = MemoryStore(tmp / "memory.db", shared_text_encoder(), SceneCNNEncoder())
    n_init = int(getattr(session, "n_init_states", 50))
    t0 = time.perf_counter()

    def run_first(init: int) -> tuple[bool, np.ndarray]:
        obs = session.reset(seed=init, init_state=init)
        home = np.asarray(obs.robot_state, float).copy()
        r = run_policy(session, load_policy(pair.first_policy, session), pair.first, max_steps, record=False)
        return r.success, home

    try:
        # B's memory bank: B's successful rollouts of subtask 2 after A (where B is known to work), on
        # seeds disjoint from the evaluation seeds.
        recorded = 0
        for k in range(memory_seeds * 3):
            if recorded >= memory_seeds:
                break
            init = (seed_offset + seeds + k) % n_init
            ok, _ = run_first(init)
            if not ok:
                continue
            r = run_policy(session, load_policy(pair.second_policy, session), pair.second, max_steps,
                           record_images_every=5)
            if r.success and r.trajectory is not None:
                store.add_trajectory(r.trajectory)
                recorded += 1
        log(f"[handoff] memory bank: {recorded} successful rollouts of {pair.second_policy} "
            f"({time.perf_counter() - t0:.0f} s)")
        conds = ["direct", "default"] + (["bridged", "nearest"] if recorded else [])
        results: dict[str, list[bool]] = {c: [] for c in conds}
        first_failed = 0
        bridge_failed: dict[str, int] = {"bridged": 0, "nearest": 0}
        for s in range(seeds):
            init = (seed_offset + s) % n_init
            outcome: dict[str, bool] = {}
            for cond in results:
                ok, home = run_first(init)
                if not ok:
                    break
                if cond == "default":
                    _go_home(session, home)
                    if pair.check_after_home:
                        held = session.evaluate([pair.check_after_home])[0].satisfied
                        log(f"[handoff] seed {init} default start: {pair.check_after_home} = {held}")
                elif cond in ("bridged", "nearest"):
                    obs = session.observe(("agentview",))
                    cfg = BridgeConfig(estimator="rank_svm" if cond == "bridged" else "nearest", seed=s)
                    try:
                        anchors = anchors_from_store(store, pair.second_policy, pair.second.instruction,
                                                     obs.images["agentview"], l=cfg.l)
                        plan = select_target(build_distribution(anchors, cfg), obs.robot_state, cfg)
                        execute_plan(session, plan, instruction=pair.second.instruction,
                                     from_policy=pair.first_policy, to_policy=pair.second_policy, record_images=False)
                    except Exception as exc:  # noqa: BLE001 -- counted and reported, B still runs
                        bridge_failed[cond] += 1
                        log(f"[handoff] seed {init} {cond}: bridge failed: {exc}")
                r = run_policy(session, load_policy(pair.second_policy, session), pair.second, max_steps, record=False)
                outcome[cond] = bool(r.success)
            if len(outcome) < len(results):
                first_failed += 1
                log(f"[handoff] seed {init}: {pair.first_policy} failed subtask 1; seed not evaluable")
                continue
            for cond, v in outcome.items():
                results[cond].append(v)
            log(f"[handoff] seed {init}: {outcome} ({time.perf_counter() - t0:.0f} s)")
    finally:
        session.close()
        store.close()
    rows = []
    for cond in ("direct", "bridged", "nearest", "default"):
        outcomes = results.get(cond, [])
        k, n = int(sum(outcomes)), len(outcomes)
        lo, hi = wilson(k, n)
        rows.append({"pair": pair.label, "condition": cond, "n": n, "successes": k,
                     "success_rate": k / n if n else None, "ci95_low": lo, "ci95_high": hi,
                     "first_policy_failures": first_failed, "bridge_failures": bridge_failed.get(cond, 0),
                     "memory_rollouts": recorded, "run": cond in results})
    return rows


def handoff_report(pairs: tuple[HandoffPair, ...] = DEFAULT_PAIRS, seeds: int = 20, memory_seeds: int = 6,
                   **kwargs: Any) -> BenchReport:
    rows: list[dict[str, Any]] = []
    notes: list[str] = []
    for pair in pairs:
        prow = run_handoff(pair, seeds=seeds, memory_seeds=memory_seeds, **kwargs)
        rows += prow
        rate = {r["condition"]: r["success_rate"] for r in prow}
        if rate["direct"] is None:
            notes.append(f"{pair.label}: no evaluable seeds (policy A never succeeded)")
            continue
        if rate["bridged"] is None:
            notes.append(f"{pair.label}: B never succeeded on the memory seeds, so there is no memory bank to "
                         "bridge to; bridged/nearest not run")
            continue
        if rate["direct"] >= rate["default"] - 0.1:
            notes.append(f"{pair.label}: direct handoff ({rate['direct']:.2f}) is not clearly below the default start "
                         f"({rate['default']:.2f}) — this pair has no real start-state mismatch, so it cannot show "
                         "what the bridge adds")
        notes.append(f"{pair.label}: bridged {rate['bridged']:.2f} vs 0.9 x default = {0.9 * rate['default']:.2f}; "
                     f"nearest-target bridge {rate['nearest']:.2f}")
    figures = {f"{r['pair']}|{r['condition']}": r["success_rate"] for r in rows}
    return BenchReport("bridge_handoff", figures, rows=rows, notes=notes)
