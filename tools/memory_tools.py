"""Memory tools: hierarchical retrieval from the trajectory memory, trajectory windows, statistics.

The memory holds every recorded rollout as linked nodes (subtask instruction, observation, robot
state). Retrieval is the paper's Retrieve(g, o): the K_text nodes whose instruction is closest to g,
then the K_vis of those whose observation is closest to o. Node images are returned as resource
links (``roboharness://memory/nodes/{id}.png``), never inline.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from tools.context import ToolContext
from tools.registry import Tool, tool
from tools.resources import ResourceRef, ResourceStore


def _memory(ctx: ToolContext) -> Any:
    return ctx.service("memory")


def _image_ref(ctx: ToolContext, memory: Any, node_id: int) -> ResourceRef | None:
    """Copy a node's PNG into the resource store (once per call) and return its link."""
    try:
        resources: ResourceStore = ctx.service("resources")
    except KeyError:
        return None
    png = memory.get_image_png(node_id)
    if png is None:
        return None
    return resources.put(f"memory/nodes/{node_id}.png", png, "image/png", f"observation of memory node {node_id}")


# ---- retrieve_memory ----------------------------------------------------------------------------
class RetrieveMemoryInput(BaseModel):
    instruction: str = Field(min_length=1, max_length=500, description="the subtask instruction g to look up")
    session_id: str | None = Field(None, min_length=1, max_length=128,
                                   description="an episode session whose current agentview frame is the "
                                                     "query observation o (visual stage); omit to rank by text only")
    policy: str | None = Field(None, max_length=128, description="restrict to this policy's memory bank M_i")
    success_only: bool = Field(True, description="only nodes of trajectories that reached their goal")
    include_bridges: bool = Field(False,
                                  description="also return nodes of Memory Bridge handoff trajectories")
    k_text: int = Field(256, ge=1, le=100_000, description="K_text: candidate nodes kept by the text stage")
    k_vis: int = Field(10, ge=1, le=100, description="K_vis: nodes returned after the visual stage")
    min_text_score: float | None = Field(None, ge=-1, le=1,
                                         description="drop instructions with a lower cosine "
                                                                         "to the query (null = no threshold)")
    with_images: bool = Field(False, description="attach each node's stored observation as a resource link")


class MemoryHit(BaseModel):
    node_id: int = Field(description="memory node id (pass it to get_trajectory_window)")
    trajectory_id: int = Field(description="the trajectory (one recorded rollout) the node belongs to")
    step_index: int = Field(ge=0, description="offset of the node inside its trajectory")
    trajectory_length: int = Field(ge=1, description="number of nodes of that trajectory")
    instruction: str = Field(description="the stored subtask instruction of the node")
    policy: str = Field(description="the policy that executed the trajectory")
    success: bool = Field(description="whether that trajectory reached its goal")
    text_score: float = Field(description="cosine of the query instruction with the node's instruction")
    visual_score: float | None = Field(description="cosine of the query observation with the node's (null if "
                                                   "no observation was compared)")
    robot_state: list[float] = Field(description="the node's 16-d robot state: 7 joints, eef xyz, eef quat xyzw, "
                                                 "2 finger positions")
    image: ResourceRef | None = Field(None, description="the node's observation, if asked for and stored")


class RetrieveMemoryResult(BaseModel):
    hits: list[MemoryHit] = Field(description="best first: by visual score, ties by text score")
    searched_nodes: int = Field(ge=0, description="nodes in the memory (all policies)")
    used_observation: bool = Field(description="whether a visual stage was run")


@tool("retrieve_memory", "memory", RetrieveMemoryInput, RetrieveMemoryResult, read_only=True, idempotent=True)
def retrieve_memory(inp: RetrieveMemoryInput, ctx: ToolContext) -> RetrieveMemoryResult:
    """Find where a subtask was done before: nodes of recorded rollouts whose instruction is most similar to
    `instruction` (top K_text) and, among those, whose observation is most similar to the current camera frame
    of `session_id` (top K_vis). Use `policy` to ask one policy's memory ("has tamp done this here?"), and the
    returned robot states to see where that policy usually starts. Follow up with get_trajectory_window."""
    memory = _memory(ctx)
    image = None
    if inp.session_id is not None:
        with ctx.service("sessions").use(inp.session_id, "memory retrieval") as live:
            image = live.sim.observe(("agentview",)).images.get("agentview")
    hits = memory.retrieve(inp.instruction, image, k_text=inp.k_text, k_vis=inp.k_vis, policy=inp.policy,
                           success_only=inp.success_only, include_bridges=inp.include_bridges,
                           min_text_score=inp.min_text_score)
    out = []
    lengths: dict[int, int] = {}
    for h in hits:
        win = memory.get_node(h.node_id, window=0)
        if h.trajectory_id not in lengths:
            lengths[h.trajectory_id] = memory.get_trajectory_info(h.trajectory_id).n_nodes
        out.append(MemoryHit(node_id=h.node_id, trajectory_id=h.trajectory_id, step_index=win.node.step_index,
                             trajectory_length=lengths[h.trajectory_id], instruction=h.instruction,
                             policy=h.policy, success=h.success, text_score=h.text_score,
                             visual_score=h.visual_score, robot_state=[float(v) for v in win.node.robot_state],
                             image=_image_ref(ctx, memory, h.node_id) if inp.with_images else None))
    return RetrieveMemoryResult(hits=out, searched_nodes=memory.counts()["nodes"], used_observation=image is not None)


# ---- get_trajectory_window ----------------------------------------------------------------------
class TrajectoryWindowInput(BaseModel):
    node_id: int = Field(ge=1, le=2**63 - 1, description="a node id from retrieve_memory")
    window: int = Field(5, ge=0, le=200, description="l: how many steps before and after the node to return")
    with_images: bool = Field(False, description="attach each node's stored observation as a resource link")


class WindowNode(BaseModel):
    node_id: int = Field(description="memory node id")
    step_index: int = Field(ge=0, description="offset inside the trajectory")
    t: float = Field(description="seconds since the start of the rollout")
    instruction: str = Field(description="the active subtask instruction at this step")
    robot_state: list[float] = Field(description="16-d robot state (joints, eef xyz, eef quat xyzw, fingers)")
    image: ResourceRef | None = Field(None, description="stored observation, if asked for and stored")


class TrajectoryWindowResult(BaseModel):
    trajectory_id: int = Field(description="the rollout the node belongs to")
    policy: str = Field(description="the policy that executed it")
    instruction: str = Field(description="the rollout's instruction")
    skill: str = Field(description="task type of the rollout")
    success: bool = Field(description="whether it reached its goal")
    is_bridge: bool = Field(description="whether it was a Memory Bridge handoff")
    context: dict[str, Any] = Field(description="context tags: scene, objects, perturbation, ...")
    trajectory_length: int = Field(ge=1, description="number of nodes of the rollout")
    center_index: int = Field(ge=0, description="position of the requested node inside `nodes`")
    nodes: list[WindowNode] = Field(description="the requested node and its temporal neighbours, in order")


@tool("get_trajectory_window", "memory", TrajectoryWindowInput, TrajectoryWindowResult, read_only=True,
      idempotent=True)
def get_trajectory_window(inp: TrajectoryWindowInput, ctx: ToolContext) -> TrajectoryWindowResult:
    """Show what happened around a memory node: the `window` steps before and after it in its rollout (robot
    states, instructions, optionally images), and that rollout's policy, outcome and context."""
    memory = _memory(ctx)
    win = memory.get_node(inp.node_id, window=inp.window)
    traj = memory.get_trajectory_info(win.node.trajectory_id)
    nodes = [WindowNode(node_id=n.id, step_index=n.step_index, t=n.t, instruction=n.instruction,
                        robot_state=[float(v) for v in n.robot_state],
                        image=_image_ref(ctx, memory, n.id) if inp.with_images and n.has_image else None)
             for n in win.neighbours]
    return TrajectoryWindowResult(
        trajectory_id=traj.id, policy=traj.policy, instruction=traj.instruction, skill=traj.skill,
        success=traj.success, is_bridge=traj.is_bridge, context=traj.context, trajectory_length=traj.n_nodes,
        center_index=[n.id for n in win.neighbours].index(win.node.id), nodes=nodes)


# ---- policy_statistics --------------------------------------------------------------------------
class PolicyStatisticsInput(BaseModel):
    policy: str | None = Field(None, max_length=128, description="only this policy (null = all)")
    skill: str | None = Field(None, max_length=64,
                              description="only this task type, e.g. pick_place, open_drawer")
    scene: str | None = Field(None, max_length=128, description="only this scene")
    objects: str | None = Field(None, max_length=500,
                                description="only this object set (comma-separated, sorted)")
    perturbation: str | None = Field(None, max_length=32,
                                     description="only this perturbation category ('none' = nominal)")
    group_by: list[str] = Field(default_factory=lambda: ["policy", "skill"],
                                max_length=8,
                                description="columns to group by: policy, skill, scene, objects, perturbation")


class StatRow(BaseModel):
    group: dict[str, str] = Field(description="the grouping columns and their values")
    successes: int = Field(ge=0, description="successful rollouts")
    failures: int = Field(ge=0, description="failed rollouts")
    trials: int = Field(ge=0, description="successes + failures")
    success_rate_posterior_mean: float = Field(description="mean of Beta(1+successes, 1+failures)")
    ci95_low: float = Field(description="2.5% quantile of that posterior")
    ci95_high: float = Field(description="97.5% quantile of that posterior")
    mean_duration_s: float | None = Field(description="mean rollout duration in seconds (null if not recorded)")


class PolicyStatisticsResult(BaseModel):
    rows: list[StatRow] = Field(description="one row per group")


@tool("policy_statistics", "memory", PolicyStatisticsInput, PolicyStatisticsResult, read_only=True, idempotent=True)
def policy_statistics(inp: PolicyStatisticsInput, ctx: ToolContext) -> PolicyStatisticsResult:
    """How well each policy has done so far, from every recorded rollout: successes, failures and a Bayesian
    success rate (Beta posterior mean with a 95% interval) per policy x task type x context. Few trials give a
    wide interval: prefer a policy whose interval is high, not one lucky success."""
    rows = _memory(ctx).statistics(policy=inp.policy, skill=inp.skill, scene=inp.scene, objects=inp.objects,
                                   perturbation=inp.perturbation, group_by=tuple(inp.group_by))
    return PolicyStatisticsResult(rows=[
        StatRow(group=r.group, successes=r.successes, failures=r.failures, trials=r.trials,
                success_rate_posterior_mean=r.posterior_mean, ci95_low=r.ci95_low, ci95_high=r.ci95_high,
                mean_duration_s=r.mean_duration_s) for r in rows])


TOOLS: list[Tool] = [retrieve_memory, get_trajectory_window, policy_statistics]
