"""Memory Bridge tools: build a bridge, execute it, score a state against a policy's region.

The maths is ``bridge.targets``; these handlers fetch the session's current state and
observation, retrieve the next policy's anchors from memory, read the parameters from the tunable
store, and keep built plans (by ``bridge_id``) until they are executed.
"""

from __future__ import annotations

import secrets
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, Field

from bridge.anchors import anchors_from_store
from bridge.distribution import SupportVerdict
from bridge.execution import execute_plan
from bridge.targets import BridgeConfig, BridgePlan, SpatialDistribution, build_distribution, score_state
from bridge.targets import select_target as _select_target
from core import phases
from core.errors import InvalidState, NotFound
from sim.recorded import caption
from tools.registry import tool

_MAX_PLANS = 64


class UnknownBridge(NotFound):
    kind = "bridge"


@dataclass
class _Stored:
    session_id: str
    policy: str
    from_policy: str
    instruction: str
    plan: BridgePlan
    dist: SpatialDistribution


_PLANS: OrderedDict[str, _Stored] = OrderedDict()
_PLANS_LOCK = threading.Lock()


def _remember(entry: _Stored) -> str:
    bid = f"br-{secrets.token_hex(16)}"  # unguessable: holding it is what lets a client execute the bridge
    with _PLANS_LOCK:
        _PLANS[bid] = entry
        while len(_PLANS) > _MAX_PLANS:
            _PLANS.popitem(last=False)
    return bid


def _recall(bridge_id: str) -> _Stored:
    with _PLANS_LOCK:
        if bridge_id not in _PLANS:
            raise _unknown_bridge(bridge_id)
        return _PLANS[bridge_id]


def _unknown_bridge(bridge_id: str) -> UnknownBridge:
    # No listing of the bridges there are: they belong to other clients' sessions too.
    return UnknownBridge(bridge_id, (), field="bridge_id",
                         hint="bridge ids come from build_bridge for that session and expire after 64 newer bridges")


def distribution_for(ctx: Any, session_id: str, policy: str, instruction: str, *, use_image: bool = True,
                     success_only: bool = True) -> tuple[SpatialDistribution, NDArray[np.float64], BridgeConfig]:
    """Anchors from ``policy``'s bank for (instruction, current observation) -> fitted distribution.
    Returns it with the session's current robot state and the config read from the parameter store."""

    params = ctx.service("params")
    config = BridgeConfig.from_params(params)
    with ctx.service("sessions").use(session_id, "memory bridge") as live:
        obs = live.sim.observe(("agentview",) if use_image else ())
    image = obs.images.get("agentview") if use_image else None
    anchors = anchors_from_store(ctx.service("memory"), policy, instruction, image,
                                 k_text=int(params.get("bridge.k_text")), k_vis=int(params.get("bridge.k_vis")),
                                 l=config.l, success_only=success_only)
    return build_distribution(anchors, config), np.asarray(obs.robot_state, float), config


def _name(description: str) -> Any:
    return Field(min_length=1, max_length=128, description=description)


def _instruction(description: str) -> Any:
    return Field(min_length=1, max_length=500, description=description)


# ---- build_bridge -------------------------------------------------------------------------------
class BuildBridgeInput(BaseModel):
    session_id: str = _name("the episode session whose robot needs a handoff")
    policy: str = _name("the NEXT policy, the one that will take over after the bridge")
    instruction: str = _instruction("the next subtask's instruction, as the next policy will get it")
    from_policy: str = Field("", max_length=128,
                             description="the policy that just finished (context of the stored bridge)")
    use_image: bool = Field(True, description="use the current camera image in retrieval (visual stage); "
                                              "false retrieves by instruction only")
    seed: int = Field(0, ge=0, le=2**31 - 1,
                      description="seed of candidate sampling (same seed, same target)")


class AnchorOut(BaseModel):
    node_id: str = Field(description="memory node id of the anchor (get_trajectory_window shows it)")
    trajectory_id: str = Field(description="trajectory the anchor belongs to")
    similarity: float = Field(description="retrieval similarity of the anchor (visual, else text)")
    n_expanded: int = Field(description="nodes of its trajectory used around it (up to 2l+1)")


class BuildBridgeResult(BaseModel):
    bridge_id: str = Field(description="pass to execute_bridge")
    policy: str = Field(description="the next policy the bridge hands over to")
    target_state: list[float] = Field(description="s*: 16-d robot state (7 joints, eef xyz, eef quat xyzw, 2 fingers)")
    target_eef_position: list[float] = Field(description="grip-site position of s*, metres, world frame")
    target_score: float = Field(
        description="f_score(s*): progress relative to the anchors (>= 0 by construction), seconds"
    )
    support_distance: float = Field(description="distance of s* to the nearest retrieved memory state (<= epsilon)")
    epsilon: float = Field(description="support radius ε of R_conf used")
    motion_cost: float = Field(description="C_motion(s_t, s*): weighted joint-space distance, radians")
    lambda_motion: float = Field(description="λ_motion used in the objective f_score − λ·C_motion")
    current_support_distance: float = Field(description="distance of the CURRENT state to memory; > ε means the "
                                                        "next policy would start out of distribution")
    current_score: float = Field(description="f_score of the current state (meaningful only if inside support)")
    anchors: list[AnchorOut] = Field(description="the retrieved anchors, as evidence")
    n_candidates: int = Field(description="candidate states considered")
    n_admissible: int = Field(description="candidates in R_conf ∩ S_plan with f_score >= 0")
    rejected: dict[str, int] = Field(description="candidates rejected, by the first constraint they failed")
    path: list[list[float]] = Field(description="planned grip-site waypoints (xyz) from the current state to s*")
    estimator: str = Field(description="progress estimator used (rank_svm = the paper's pairwise ranking SVM)")
    kinematic_candidates: bool = Field(description="candidates were sampled in joint space with the grip-site pose "
                                                   "from the arm's forward kinematics (calibrated on memory), so "
                                                   "s* is a state the robot can be in; false: component-wise")
    build_ms: float = Field(description="time to construct the bridge (distribution + selection), ms")


def _anchors_out(plan: BridgePlan) -> list[AnchorOut]:
    return [AnchorOut(node_id=a.node_id, trajectory_id=a.trajectory_id, similarity=a.similarity,
                      n_expanded=a.n_expanded) for a in plan.anchors]


@tool("build_bridge", "bridge", BuildBridgeInput, BuildBridgeResult, read_only=True)
def build_bridge_tool(inp: BuildBridgeInput, ctx: Any) -> BuildBridgeResult:
    """Plan a Memory Bridge: a handoff state s* from which the NEXT policy is known to work.

    Call this between two subtasks run by different policies (or whenever score_state says the
    robot is out of the next policy's distribution). It retrieves the next policy's successful
    trajectories for the next instruction and the current image, learns which states are "further
    along" there (pairwise-ranking SVM), keeps candidates within ε of those memory states that the
    arm can reach, and picks the best progress-minus-motion-cost state. Nothing moves yet: pass
    the returned bridge_id to execute_bridge. Fails with no_admissible_target (naming the
    constraint that rejected every candidate) when there is no valid handoff state.
    """
    import time

    t0 = time.perf_counter()
    dist, s_t, config = distribution_for(ctx, inp.session_id, inp.policy, inp.instruction,
                                         use_image=inp.use_image)
    config = BridgeConfig(**{**config.__dict__, "seed": inp.seed})
    plan = _select_target(dist, s_t, config, t_start=t0)
    bid = _remember(_Stored(inp.session_id, inp.policy, inp.from_policy, inp.instruction, plan, dist))
    return BuildBridgeResult(
        bridge_id=bid, policy=inp.policy, target_state=[float(v) for v in plan.target_state],
        target_eef_position=[float(v) for v in plan.target_state[7:10]], target_score=plan.target_score,
        support_distance=plan.support_distance, epsilon=plan.epsilon, motion_cost=plan.motion_cost,
        lambda_motion=plan.lambda_motion, current_support_distance=plan.current_support_distance,
        current_score=plan.current_score, anchors=_anchors_out(plan), n_candidates=plan.n_candidates,
        n_admissible=plan.n_admissible, rejected=plan.rejected,
        path=[[float(v) for v in p[7:10]] for p in plan.path[:: max(1, len(plan.path) // 6)]] +
             [[float(v) for v in plan.path[-1][7:10]]],
        estimator=plan.estimator, kinematic_candidates=dist.kinematics is not None, build_ms=plan.build_ms)


# ---- execute_bridge -----------------------------------------------------------------------------
class ExecuteBridgeInput(BaseModel):
    session_id: str = _name("the session the bridge was built for")
    bridge_id: str = _name("id returned by build_bridge")
    max_steps: int = Field(300, ge=1, le=2000, description="simulator steps allowed (20 per second)")
    store_in_memory: bool = Field(True,
                                  description="record the executed handoff in memory (is_bridge) so later "
                                                    "handoffs can retrieve it")


class ExecuteBridgeResult(BaseModel):
    bridge_id: str = Field(description="the executed bridge")
    steps: int = Field(description="simulator steps taken")
    reached: bool = Field(
        description="the grip site reached the target (within tolerance) with the target's hand state"
    )
    position_error: float = Field(description="final grip-site distance to the target, metres")
    joint_error: float = Field(description="final distance of the 7 arm joints to s*'s joints, radians (the next "
                                           "policy reads its joints, not only the hand pose)")
    posture_controlled: bool = Field(description="the arm's null-space posture was driven to s*'s joints during the "
                                                 "bridge (false: the hand pose only)")
    final_support_distance: float = Field(description="distance of the final state to the next policy's memory states")
    in_support: bool = Field(description="final state within ε of memory: the next policy starts in distribution")
    epsilon: float = Field(description="support radius ε used")
    trajectory_id: int | None = Field(description="memory id of the stored handoff trajectory (null if not stored)")
    log: list[str] = Field(description="motion notes (e.g. a waypoint that timed out)")


@tool("execute_bridge", "bridge", ExecuteBridgeInput, ExecuteBridgeResult, long_running=True)
def execute_bridge_tool(inp: ExecuteBridgeInput, ctx: Any) -> ExecuteBridgeResult:
    """Move the robot along a planned bridge to its handoff state, then stop (the next policy runs next).

    Reports progress per step and can be cancelled. The result says whether the target was reached
    and whether the final state lies inside the next policy's support region; the executed handoff
    is stored in memory as a bridge trajectory unless store_in_memory is false.
    """

    entry = _recall(inp.bridge_id)
    if entry.session_id != inp.session_id:  # built for another session: as if it did not exist
        raise _unknown_bridge(inp.bridge_id)
    with ctx.service("sessions").use(inp.session_id, "execute_bridge") as live:
        caption(live.sim, f"subtask: {entry.instruction}", f"Memory Bridge to {entry.policy}")
        current = entry.dist.canonical(live.sim.observe().robot_state)[0]  # same quaternion hemisphere as the plan
        if float(np.linalg.norm(current - entry.plan.current_state)) > 0.05:
            raise InvalidState("the robot moved since this bridge was built; build a new bridge", field="bridge_id")
        done = execute_plan(live.sim, entry.plan, instruction=entry.instruction, from_policy=entry.from_policy,
                            to_policy=entry.policy, max_steps=inp.max_steps, progress=ctx.report_progress,
                            cancelled=(lambda: bool(ctx.cancelled and ctx.cancelled())))
        live.steps += done.steps
    traj_id = None
    if inp.store_in_memory:
        with phases.timed("memory_write"):
            traj_id = int(ctx.service("memory").add_trajectory(done.record))
    d = float(entry.dist.support_distance(done.final_state)[0])
    return ExecuteBridgeResult(bridge_id=inp.bridge_id, steps=done.steps, reached=done.reached,
                               position_error=done.position_error, joint_error=done.joint_error,
                               posture_controlled=done.posture_controlled, final_support_distance=d,
                               in_support=d <= entry.dist.epsilon, epsilon=entry.dist.epsilon,
                               trajectory_id=traj_id, log=done.log)


# ---- score_state --------------------------------------------------------------------------------
class ScoreStateInput(BaseModel):
    session_id: str = _name("the session whose current robot state is scored")
    policy: str = _name("the policy whose in-distribution region the state is scored against")
    instruction: str = _instruction("the subtask that policy would run next")
    use_image: bool = Field(True, description="use the current camera image in retrieval")


class ScoreStateResult(BaseModel):
    policy: str = Field(description="the policy scored against")
    compatible: bool = Field(description="true if the state is inside the policy's region (no bridge needed)")
    verdict: SupportVerdict = Field(description="in_distribution: within the threshold of the policy's memory "
                                                "states (compatible); else out_of_distribution")
    support_distance: float = Field(description="distance to the nearest retrieved memory state of that policy")
    threshold: float = Field(description="support distance accepted as in distribution (accept_support · ε)")
    epsilon: float = Field(description="support radius ε")
    progress_score: float = Field(description="f_score of the state relative to the anchors (seconds; >0 = ahead)")
    score: float = Field(description="normalised compatibility exp(−d/ε) in (0, 1]")
    n_memory_states: int = Field(description="memory states forming the region")
    anchors: list[AnchorOut] = Field(description="the retrieved anchors, as evidence")


@tool("score_state", "bridge", ScoreStateInput, ScoreStateResult, read_only=True, idempotent=True)
def score_state_tool(inp: ScoreStateInput, ctx: Any) -> ScoreStateResult:
    """Score the robot's current state against a policy's in-distribution region (state–policy compatibility).

    Uses the same region the Memory Bridge builds: the policy's successful trajectories for this
    instruction, within ε. compatible=false means the policy would start from a state it has not
    seen work — build_bridge first.
    """
    dist, s_t, config = distribution_for(ctx, inp.session_id, inp.policy, inp.instruction, use_image=inp.use_image)
    c = score_state(dist, s_t, config.accept_support)
    anchors = [AnchorOut(node_id=a.node_id, trajectory_id=a.trajectory_id, similarity=float(a.similarity),
                         n_expanded=int((dist.groups == i).sum())) for i, a in enumerate(dist.anchors)]
    return ScoreStateResult(policy=inp.policy, compatible=c.verdict == "in_distribution", verdict=c.verdict,
                            support_distance=c.support_distance, threshold=c.threshold, epsilon=c.epsilon,
                            progress_score=c.progress_score, score=c.normalised, n_memory_states=c.n_memory_states,
                            anchors=anchors)


TOOLS = [build_bridge_tool, execute_bridge_tool, score_state_tool]
