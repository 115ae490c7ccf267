"""The four starts of policy B from one snapshot of A's terminal state (the handoff benchmark).

Kept apart from the seed loop so that each condition's evidence is easy to read: for every start,
B's outcome and the support distance of the state B started from (against B's region, built from
the anchors retrieved at A's terminal observation); for the two bridges, the plan (target score,
target support distance, admissible candidates, rejections by constraint, construction time) and
the execution (steps, whether the target was reached, the position error).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from bridge.anchors import anchors_from_store
from bridge.execution import execute_plan
from bridge.targets import BridgeConfig, build_distribution, score_state, select_target
from core.errors import RoboHarnessError
from lab.handoff.snapshot import SessionSnapshot
from policies.primitives import MotionContext, MotionExecutor, Pose, move_through, set_gripper
from policies.runner import run_policy
from policies.safety import SafetyFilter


def go_home(session: Any, home: np.ndarray, max_steps: int = 200) -> int:
    """Servo the grip site back to the episode's initial pose, hand open (B's default start):
    open the hand, rise to at least the home height where it is, then move to the home pose."""
    obs = session.observe()
    ctx = MotionContext(obs)
    start = Pose(home[7:10].copy(), home[10:14].copy())
    up = Pose(np.array([obs.robot_state[7], obs.robot_state[8], max(obs.robot_state[9], home[9])]), start.quat)

    def motion():  # type: ignore[no-untyped-def]
        yield from set_gripper(ctx, close=False, steps=10)
        return (yield from move_through(ctx, [up, start], final_tol=0.01))

    ex = MotionExecutor(ctx, motion())
    safety = SafetyFilter()
    steps = 0
    while steps < max_steps:
        a = ex.act(obs)
        if a is None:
            break
        obs = session.step(safety.filter(a, obs.robot_state))
        steps += 1
    return steps


def _bridge(runner: Any, estimator: str, seed: int, image: np.ndarray | None, s_t: np.ndarray) -> dict[str, Any]:
    """Retrieve B's anchors, build the plan with ``estimator``, execute it; all timings kept."""

    pair = runner.pair
    cfg = BridgeConfig(estimator=estimator, seed=seed)
    out: dict[str, Any] = {"estimator": estimator}
    try:
        t0 = time.perf_counter()
        anchors = anchors_from_store(runner.store, pair.second_policy, pair.second.instruction, image, l=cfg.l)
        t1 = time.perf_counter()
        dist = build_distribution(anchors, cfg)
        plan = select_target(dist, s_t, cfg, t_start=t1)
        plan_kinematic = dist.kinematics is not None
        out |= {"retrieval_ms": (t1 - t0) * 1e3, "build_ms": plan.build_ms, "fit_ms": plan.fit_ms,
                "n_anchors": len(anchors), "target_score": plan.target_score,
                "target_support": plan.support_distance, "start_support": plan.current_support_distance,
                "motion_cost": plan.motion_cost, "n_admissible": plan.n_admissible, "rejected": plan.rejected,
                "needed": plan.needed,
                "target_state": [float(v) for v in plan.target_state]}
        done = execute_plan(runner.session, plan, instruction=pair.second.instruction,
                            from_policy=pair.first.policy, to_policy=pair.second_policy, record_images=False)
        gap = np.abs(done.final_state - plan.target_state)
        out |= {"exec_steps": done.steps, "reached": done.reached, "position_error": done.position_error,
                "joint_error": done.joint_error, "posture_controlled": done.posture_controlled,
                "kinematic_candidates": plan_kinematic,
                "final_state": [float(v) for v in done.final_state],
                # where the executed state misses the target: joints (rad) vs grip-site pose vs fingers
                "final_gap": {"joints": float(np.linalg.norm(gap[:7])), "eef_pos": float(np.linalg.norm(gap[7:10])),
                              "fingers": float(np.linalg.norm(gap[14:16]))}}
    except RoboHarnessError as exc:  # counted and reported; B still runs from wherever the arm is
        out["error"] = f"{type(exc).__name__}: {exc}"
    return out


def run_conditions(runner: Any, seed: int, home: np.ndarray, conditions: Sequence[str]) -> dict[str, Any]:
    """B from A's terminal state, once per condition, each from the same snapshot."""

    session, pair = runner.session, runner.pair
    snap = SessionSnapshot.take(session)
    obs = session.observe(("agentview",))
    image = obs.images.get("agentview")
    a_state = np.asarray(obs.robot_state, float).copy()
    region = None
    if pair.second_policy in set(runner.store.policies()):
        try:
            cfg = BridgeConfig(seed=seed)
            region = build_distribution(anchors_from_store(runner.store, pair.second_policy,
                                                           pair.second.instruction, image, l=cfg.l), cfg)
        except Exception:  # noqa: BLE001 -- no bank for B: the bridges below report it per condition
            region = None
    out: dict[str, Any] = {"a_terminal_state": [float(v) for v in a_state], "conditions": {}}
    for cond in conditions:
        snap.restore(session)
        info: dict[str, Any] = {}
        if cond == "default":
            info["home_steps"] = go_home(session, home)
            info["kept"] = {p: bool(session.evaluate([p])[0].satisfied) for p in pair.keep}
        elif cond in ("bridged", "nearest"):
            info["bridge"] = _bridge(runner, "rank_svm" if cond == "bridged" else "nearest", seed, image, a_state)
            info["kept"] = {p: bool(session.evaluate([p])[0].satisfied) for p in pair.keep}
        start = np.asarray(session.observe().robot_state, float)
        if region is not None:
            comp = score_state(region, start)
            info |= {"start_support": comp.support_distance, "start_score": comp.progress_score}
        r = run_policy(session, runner.load(pair.second_policy, session), pair.second, pair.max_steps, record=False)
        info |= {"success": bool(r.success), "steps": r.steps, "failure": r.failure_reason}
        out["conditions"][cond] = info
    return out
