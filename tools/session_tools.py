"""Session tools: discover suites and tasks, start an episode, observe it, check its goal, end it.

An episode session owns one simulator; every other tool group acts on a ``session_id`` returned by
``start_session``. Observations carry the robot state and what a perception system would report;
images are stored as resources and returned as links with a tiny preview.
"""

from __future__ import annotations

import base64
from typing import Annotated, Any, Literal, cast

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, Field

from sim.recorded import FILM_SIZE, caption
from sim.types import ROBOT_STATE_LAYOUT, Perturbation
from tools.context import ToolContext
from tools.registry import Tool, tool
from tools.resources import ResourceRef, ResourceStore, status_uri, thumbnail_png
from tools.sessions import SessionManager

SessionId = Field(min_length=1, max_length=128, description="id returned by start_session")
TaskRef = Annotated[str, Field(min_length=1, max_length=128)] | Annotated[int, Field(ge=0, le=10_000)]
Camera = Literal["agentview", "wrist"]


def _sessions(ctx: ToolContext) -> SessionManager:
    return cast(SessionManager, ctx.service("sessions"))


def _resources(ctx: ToolContext) -> ResourceStore:
    return cast(ResourceStore, ctx.service("resources"))


# ---- list_suites ---------------------------------------------------------------------------------
class ListSuitesInput(BaseModel):
    pass


class SuiteInfo(BaseModel):
    name: str = Field(description="suite name, pass it as `suite` to list_tasks and start_session")
    n_tasks: int = Field(ge=0, description="number of tasks in the suite")


class ListSuitesResult(BaseModel):
    suites: list[SuiteInfo] = Field(description="the task suites this server can run")


@tool("list_suites", "session", ListSuitesInput, ListSuitesResult, read_only=True, idempotent=True)
def list_suites(inp: ListSuitesInput, ctx: ToolContext) -> ListSuitesResult:
    """List the task suites (LIBERO benchmark suites and RoboHarness long-horizon suites) and how many
    tasks each has. Start here, then call list_tasks for a suite."""
    mgr = _sessions(ctx)
    return ListSuitesResult(suites=[SuiteInfo(name=s, n_tasks=len(mgr.list_tasks(s))) for s in mgr.list_suites()])


# ---- list_tasks ----------------------------------------------------------------------------------
class ListTasksInput(BaseModel):
    suite: str = Field(min_length=1, max_length=128, description="suite name from list_suites")
    limit: int = Field(default=200, ge=1, le=1000, description="at most this many tasks")


class TaskInfo(BaseModel):
    suite: str = Field(description="suite the task belongs to")
    name: str = Field(description="task name, pass it as `task` to start_session")
    index: int = Field(ge=0, description="position of the task in its suite (also accepted as `task`)")
    instruction: str = Field(description="the natural-language instruction of the task")


class ListTasksResult(BaseModel):
    suite: str = Field(description="the suite listed")
    tasks: list[TaskInfo] = Field(description="tasks of the suite, in suite order")
    total: int = Field(ge=0, description="number of tasks in the suite (may exceed len(tasks) when limited)")


def _cached_tasks(inp: ListTasksInput, ctx: ToolContext) -> ListTasksResult | None:
    """Fast path (Tool.fast): a suite listed before is answered without the worker thread."""
    tasks = _sessions(ctx).cached_tasks(inp.suite)
    return None if tasks is None else _tasks_result(inp, tasks)


@tool("list_tasks", "session", ListTasksInput, ListTasksResult, read_only=True, idempotent=True, fast=_cached_tasks)
def list_tasks(inp: ListTasksInput, ctx: ToolContext) -> ListTasksResult:
    """List the tasks of one suite with their instructions. Pick a task name (or index) for start_session.
    A task is its instruction and its scene: nothing here says how its goal is checked."""
    return _tasks_result(inp, _sessions(ctx).list_tasks(inp.suite))


def _tasks_result(inp: ListTasksInput, tasks: list[Any]) -> ListTasksResult:
    return ListTasksResult(suite=inp.suite, total=len(tasks), tasks=[
        TaskInfo(suite=t.suite, name=t.name, index=t.index, instruction=t.instruction) for t in tasks[:inp.limit]])


# ---- start_session -------------------------------------------------------------------------------
class PerturbationInput(BaseModel):
    category: Literal["robot_init", "language", "layout", "background", "lighting", "camera", "sensor_noise"] = Field(
        description="LIBERO-Plus style perturbation dimension")
    severity: float = Field(ge=0.0, le=1.0, description="0 = none … 1 = strongest")


class StartSessionInput(BaseModel):
    suite: str = Field(min_length=1, max_length=128, description="suite name from list_suites")
    task: TaskRef = Field(description="task name or index from list_tasks; its scene is loaded")
    instruction: str | None = Field(default=None, min_length=1, max_length=500,
                                    description="optional free instruction to pursue in the task's scene; the "
                                                "goal status still reports the task's own goal")
    seed: int = Field(default=0, ge=0, le=2**31 - 1, description="random seed of the episode")
    init_state: int | None = Field(default=None, ge=0, le=10_000,
                                   description="index of a fixed initial state of the task (None = seeded)")
    perturbation: PerturbationInput | None = Field(default=None, description="optional perturbation of the scene")
    record: bool = Field(default=False, description="film the episode: every step is recorded and a frame "
                                                    "rendered every record_every steps; end_session returns the video")
    record_every: int = Field(default=2, ge=1, le=100, description="steps between recorded frames")
    record_size: int = Field(default=FILM_SIZE, ge=32, le=512,
                             description="recorded frame size in pixels (square); the subtask and policy running "
                                         "are written on each frame")


class StartSessionResult(BaseModel):
    session_id: str = Field(description="pass this to every tool that acts on the episode")
    suite: str = Field(description="suite of the task")
    task: str = Field(description="task name")
    instruction: str = Field(description="the instruction to carry out, as you are given it")
    seed: int = Field(description="seed used")
    init_state: int | None = Field(description="fixed initial state used, if any")
    perturbation: PerturbationInput | None = Field(description="perturbation applied, if any")
    objects: list[str] = Field(description="names of the objects in the scene (use them in subtasks)")
    status_resource: str = Field(description="URI of the live status resource (subscribe for updates)")


@tool("start_session", "session", StartSessionInput, StartSessionResult)
def start_session(inp: StartSessionInput, ctx: ToolContext) -> StartSessionResult:
    """Start an episode: load a task's scene in the simulator (seeded, optionally perturbed) and return a
    session_id. A LIBERO scene takes several seconds to build. The server holds a limited number of
    live sessions: end sessions you no longer need with end_session."""
    pert = Perturbation(inp.perturbation.category, inp.perturbation.severity) if inp.perturbation else None
    record = {"every": inp.record_every, "size": inp.record_size} if inp.record else None
    live = _sessions(ctx).create(inp.suite, inp.task, seed=inp.seed, init_state=inp.init_state, perturbation=pert,
                                 instruction=inp.instruction, record=record)
    return StartSessionResult(session_id=live.session_id, suite=live.task.suite, task=live.task.name,
                              instruction=live.instruction, seed=live.seed, init_state=live.init_state,
                              perturbation=inp.perturbation, objects=list(live.sim.object_names()),
                              status_resource=status_uri(live.session_id))


# ---- get_observation -----------------------------------------------------------------------------
class GetObservationInput(BaseModel):
    session_id: str = SessionId
    cameras: list[Camera] = Field(default_factory=list, max_length=2,
                                  description="cameras to render (slow on CPU, ~0.1 s each); empty = no images")
    image_size: int = Field(default=128, ge=32, le=512, description="square image side in pixels")


class RobotState(BaseModel):
    joint_pos: list[float] = Field(description="7 arm joint positions, rad")
    eef_pos: list[float] = Field(description="end-effector (grip site) position x y z, metres, world frame")
    eef_quat: list[float] = Field(description="grip-site orientation quaternion x y z w")
    gripper: list[float] = Field(description="2 finger positions, metres (0.04 open … ~0.001 closed)")


class ObjectEstimate(BaseModel):
    name: str = Field(description="object name")
    position: list[float] = Field(description="estimated position x y z, metres (perception noise included)")
    quaternion: list[float] = Field(description="estimated orientation x y z w")


class ImageLink(BaseModel):
    camera: str = Field(description="camera name")
    width: int = Field(description="pixels")
    height: int = Field(description="pixels")
    resource: ResourceRef = Field(description="the full PNG frame as a resource")
    preview_png_base64: str = Field(description="a ≤32x32 PNG thumbnail, base64")


class ObservationResult(BaseModel):
    session_id: str = Field(description="the session observed")
    step: int = Field(description="control steps since the episode started")
    robot_state: RobotState = Field(description="proprioception")
    objects: list[ObjectEstimate] = Field(description="object poses as perception reports them")
    articulation: dict[str, float] = Field(description="articulated-object joints as perception reports them")
    images: list[ImageLink] = Field(description="rendered frames, stored as resources (only if cameras given)")


def _robot_state(vec: NDArray[np.float64]) -> RobotState:
    parts = {k: [float(x) for x in vec[a:b]] for k, (a, b) in ROBOT_STATE_LAYOUT.items()}
    return RobotState(**parts)


@tool("get_observation", "session", GetObservationInput, ObservationResult, read_only=True)
def get_observation(inp: GetObservationInput, ctx: ToolContext) -> ObservationResult:
    """Observe a session: robot joint and end-effector state, object poses and articulated joints as a
    perception system reports them, and optionally camera images. Images are stored as resources: the
    result holds their URI and a tiny thumbnail; read the URI only when you need the pixels."""
    store = _resources(ctx)
    with _sessions(ctx).use(inp.session_id, "get_observation") as live:
        obs = live.sim.observe(tuple(inp.cameras), inp.image_size)
        images = []
        for cam in inp.cameras:
            img = obs.images[cam]
            live.frames += 1
            ref = store.put_frame(live.session_id, live.frames, img, cam)
            images.append(ImageLink(camera=cam, width=int(img.shape[1]), height=int(img.shape[0]), resource=ref,
                                    preview_png_base64=base64.b64encode(thumbnail_png(img)).decode()))
    return ObservationResult(
        session_id=inp.session_id, step=obs.step, robot_state=_robot_state(obs.robot_state),
        objects=[ObjectEstimate(**p.to_dict()) for p in obs.perception.values()],
        articulation={k: float(v) for k, v in obs.articulation.items()}, images=images)


# ---- get_goal_status -----------------------------------------------------------------------------
class SessionInput(BaseModel):
    session_id: str = SessionId


class GoalStatusResult(BaseModel):
    session_id: str = Field(description="the session checked")
    success: bool = Field(description="whether the task's goal holds now (the simulator's own BDDL check)")
    progress: float = Field(ge=0.0, le=1.0, description="fraction of goal conditions satisfied")
    stages_completed: int = Field(ge=0, description="ordered stages completed (long-horizon tasks)")
    n_stages: int = Field(ge=0, description="number of ordered stages (0 = a single goal)")
    step: int = Field(ge=0, description="control steps taken through tools")


@tool("get_goal_status", "session", SessionInput, GoalStatusResult, read_only=True, idempotent=True)
def get_goal_status(inp: SessionInput, ctx: ToolContext) -> GoalStatusResult:
    """The evaluator's check of the episode's task: success, the fraction of goal conditions that hold,
    and stages completed, from the simulator's own predicates. Offered only by a server started for
    evaluation (ROBOHARNESS_EVALUATION=1), to score an episode after the agent is done."""
    with _sessions(ctx).use(inp.session_id, "get_goal_status") as live:
        g = live.sim.goal_status()
        step = live.steps
    return GoalStatusResult(session_id=inp.session_id, success=g.success, progress=float(g.progress),
                            stages_completed=g.stages_completed, n_stages=g.n_stages, step=step)


# ---- hold_position (long-running) ----------------------------------------------------------------
class HoldInput(BaseModel):
    session_id: str = SessionId
    steps: int = Field(ge=1, le=5000, description="control steps to hold (20 per simulated second)")


class HoldResult(BaseModel):
    session_id: str = Field(description="the session")
    steps_taken: int = Field(ge=0, description="control steps actually taken")
    step: int = Field(ge=0, description="control steps since the episode started")


def _gripper_command(state: NDArray[np.float64]) -> float:
    a, b = ROBOT_STATE_LAYOUT["gripper"]
    opening = float(np.mean(np.abs(state[a:b])))
    return -1.0 if opening > 0.035 else 1.0  # keep a closed hand closed, an open one open


@tool("hold_position", "session", HoldInput, HoldResult, long_running=True)
def hold_position(inp: HoldInput, ctx: ToolContext) -> HoldResult:
    """Keep the arm still for a number of control steps (zero motion, the gripper kept as it is), e.g.
    to let objects settle after a reset or a drop. Reports progress; can be cancelled."""
    with _sessions(ctx).use(inp.session_id, "hold_position") as live:
        caption(live.sim, "holding the arm still")
        obs = live.sim.observe()
        action = np.zeros(7)
        action[6] = _gripper_command(obs.robot_state)
        every = max(1, inp.steps // 20)
        taken = 0
        for i in range(inp.steps):
            ctx.check_cancelled()
            obs = live.sim.step(action)
            live.steps += 1
            taken += 1
            if (i + 1) % every == 0 or i + 1 == inp.steps:
                ctx.report_progress(i + 1, inp.steps, f"held {i + 1}/{inp.steps} steps")
        _sessions(ctx).notify(live.session_id, "stepped")
    return HoldResult(session_id=inp.session_id, steps_taken=taken, step=obs.step)


# ---- end_session ---------------------------------------------------------------------------------
class EndSessionResult(BaseModel):
    session_id: str = Field(description="the session ended")
    steps: int = Field(ge=0, description="control steps taken through tools during the session")
    frames_stored: int = Field(ge=0, description="frames stored as resources (they stay readable)")
    video_uri: str | None = Field(default=None, description="MP4 of the episode, if it was started with record")
    states_uri: str | None = Field(default=None, description="per-step robot states (npz), if recorded")


@tool("end_session", "session", SessionInput, EndSessionResult, destructive=True, idempotent=False)
def end_session(inp: SessionInput, ctx: ToolContext) -> EndSessionResult:
    """End an episode session and free its simulator. Its id becomes invalid; stored frames stay readable.
    A recorded session's video and robot-state trajectory become resources (video_uri, states_uri)."""
    import tempfile
    from pathlib import Path

    sessions = _sessions(ctx)
    video_uri = states_uri = None
    with sessions.use(inp.session_id, "end_session") as live:
        save = getattr(live.sim, "save", None)
        recorder = getattr(live.sim, "recorder", None)
        if callable(save) and recorder is not None and recorder.frames:
            resources = ctx.service("resources")
            with tempfile.TemporaryDirectory() as tmp:
                files = save(Path(tmp))
                video_uri = resources.put_file(f"sessions/{inp.session_id}/video.mp4", Path(files["video"]),
                                               "video/mp4", "the episode, as filmed").uri
                states_uri = resources.put_file(f"sessions/{inp.session_id}/trajectories/states.npz",
                                                Path(files["states"]), "application/octet-stream",
                                                "per-step robot states and actions").uri
    live = sessions.close(inp.session_id)
    return EndSessionResult(session_id=live.session_id, steps=live.steps, frames_stored=live.frames,
                            video_uri=video_uri, states_uri=states_uri)


def session_status(mgr: SessionManager, session_id: str) -> dict[str, Any]:
    """The JSON of roboharness://sessions/{id}/status (no simulator access, so no lock is needed)."""
    if session_id not in mgr.live_ids():
        return {"session_id": session_id, "live": False}
    return {"live": True, **mgr.get(session_id).info()}


TOOLS: list[Tool] = [list_suites, list_tasks, start_session, get_observation, hold_position, end_session]
# The evaluator's: served only when the server is started for evaluation (Settings.evaluation), so that an
# agent planning an episode cannot probe how much of the hidden goal holds.
EVALUATOR_TOOLS: list[Tool] = [get_goal_status]
