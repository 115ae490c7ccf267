"""Policy tools: run a policy from the library on one subtask in a live session.

Every action passes the safety filter; success is the simulator's own goal predicate for the
subtask. The rollout is recorded into the memory store when one is configured.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field

from core import phases
from core.errors import Cancelled, InvalidInput, RoboHarnessError
from policies.runner import FailureReason
from policies.runner import run_policy as run
from sim.recorded import caption
from sim.subtasks import SKILLS, Subtask, check_in_scene
from sim.types import ROBOT_STATE_LAYOUT
from tools.context import ToolContext
from tools.registry import tool
from tools.session_tools import RobotState

DEFAULT_MAX_STEPS = 400
MAX_STEPS_BOUND = 1500
SkillName = Literal["pick_place_on", "pick_place_in", "open", "close", "turn_on", "turn_off"]
assert set(SkillName.__args__) == set(SKILLS)  # type: ignore[attr-defined]


class SubtaskInput(BaseModel):
    skill: SkillName = Field(description="what to do: pick_place_on / pick_place_in (obj onto / into target), "
                                         "open / close (a drawer region or door), turn_on / turn_off (a stove)")
    obj: str = Field(min_length=1, max_length=128,
                     description="the object moved or the articulated part, as named in the scene "
                                 "(e.g. akita_black_bowl_1, wooden_cabinet_1_top_region, flat_stove_1)")
    target: str | None = Field(default=None, min_length=1, max_length=128,
                               description="where it goes, for pick-and-place (e.g. plate_1, "
                                           "flat_stove_1_cook_region)")
    instruction: str = Field(default="", max_length=500,
                             description="the subtask in words; language-conditioned policies read it")


class RunPolicyInput(BaseModel):
    session_id: str = Field(min_length=1, max_length=128, description="id returned by start_session")
    policy: str = Field(min_length=1, max_length=128, description="policy name from list_policies")
    subtask: SubtaskInput = Field(description="the subtask the policy should carry out")
    max_steps: int = Field(default=DEFAULT_MAX_STEPS, ge=1, le=MAX_STEPS_BOUND,
                           description="step budget (20 steps = 1 s of robot time; a pick-and-place takes "
                                       "~120-250, a drawer ~110, a stove knob ~100)")
    finish_steps: int = Field(default=60, ge=0, le=200,
                              description="once the goal holds, let the policy release and retreat for up to "
                                          "this many more steps (so the hand is not left closed on the object "
                                          "or handle); success is re-checked after them")
    record_images_every: int = Field(default=10, ge=0, le=1000,
                                     description="store a small agent-view frame every k steps in the "
                                                 "recorded trajectory (0 = none; rendering costs time)")


class RunPolicyResult(BaseModel):
    session_id: str = Field(description="the session the policy ran in")
    policy: str = Field(description="the policy that ran")
    predicate: str = Field(description="the goal predicate that decided success, e.g. (On bowl plate)")
    success: bool = Field(description="whether the subtask's goal predicate holds at the end")
    steps: int = Field(ge=0, description="simulator steps the policy took")
    failure_reason: FailureReason | None = Field(
        description="null on success; else why not: out_of_competence (the policy refused before acting), "
                    "unavailable (the policy could not be reached, e.g. its remote server is down: route around "
                    "it, this says nothing about its competence), timeout (the step budget ran out), "
                    "policy_done_without_success (it stopped by itself short of the goal), cancelled, "
                    "emergency_stop, policy_error (the policy itself failed) or simulation_error")
    message: str = Field(description="what happened, in a sentence")
    blocked_by: list[list[str]] = Field(
        default_factory=list, description="with out_of_competence: perceived states the policy needs and cannot "
        "bring about itself, as facts, e.g. [[\"is-open\", \"wooden_cabinet_1_top_region\"]] (a drawer shut over "
        "the object): another policy may give them first")
    terminal_robot_state: RobotState = Field(description="robot state when the run ended")
    clipped_actions: int = Field(ge=0, description="actions the safety filter had to change")
    safety: dict[str, Any] = Field(description="safety filter counts: actions, clipped, by_reason")
    trajectory_id: int | None = Field(description="id of the recorded rollout in the memory store, if stored")
    memory_note: str = Field(description="whether and why the rollout was (not) stored in memory")
    duration_s: float = Field(ge=0, description="wall-clock seconds the run took")
    undid: list[str] = Field(
        default_factory=list, description="earlier subtasks' predicates that run_policy reported achieved in this "
        "session and that no longer hold after this run: what this rollout undid (butter pushed out of the pan "
        "while the pudding was set in it). Deliberate ones are among them too (closing the drawer an earlier "
        "subtask opened, moving an object again)")


def _policy(ctx: ToolContext, name: str) -> Any:
    try:
        library = ctx.service("policies")
    except (KeyError, ImportError, AttributeError):
        from policies import registry as library
    return library.load_policy(name)


def _store(ctx: ToolContext, trajectory: Any) -> tuple[int | None, str]:
    if trajectory is None:
        return None, "nothing to store: the policy took no step"
    try:
        memory = ctx.service("memory")
    except KeyError:
        return None, "memory service not configured; the rollout was not stored"
    except (ImportError, AttributeError) as exc:
        return None, f"memory service unavailable ({type(exc).__name__}: {exc}); the rollout was not stored"
    try:
        with phases.timed("memory_write"):
            tid = memory.add_trajectory(trajectory)
    except RoboHarnessError as exc:  # the run happened; report it even if the store refused it
        return None, f"the memory store refused the rollout: {exc.message}"
    return int(tid), "stored in the memory store"


@tool("run_policy", "policies", RunPolicyInput, RunPolicyResult, long_running=True,
      title="Run a policy on a subtask")
def run_policy(inp: RunPolicyInput, ctx: ToolContext) -> RunPolicyResult:
    """Run one policy from the library on one subtask in a live session, for at most max_steps steps.

    The policy first says whether it can attempt the subtask at all; if not, the result has
    failure_reason "out_of_competence" and no step is taken. A policy that cannot be reached (a remote
    server that is down) gives failure_reason "unavailable": choose another policy for now. Otherwise
    it acts until the subtask's goal predicate holds, it stops by itself, or the budget runs out. Every
    action passes the safety filter
    (workspace box, step size, joint limits); clipped actions are counted. Progress is reported while it
    runs and the call can be cancelled. Success comes from the simulator's goal check, never from the
    policy. Compare policies with their cards (get_policy_card) before choosing one."""

    try:
        subtask = Subtask(inp.subtask.skill, inp.subtask.obj, inp.subtask.target, inp.subtask.instruction)
    except InvalidInput as exc:
        raise InvalidInput(exc.message, field=f"subtask.{exc.field}" if exc.field else "subtask") from None
    policy = _policy(ctx, inp.policy)
    sessions = ctx.service("sessions")

    def cancelled() -> bool:
        try:
            ctx.check_cancelled()
        except Cancelled:
            return True
        return False

    def progress(done: int, total: int, message: str) -> None:
        ctx.report_progress(float(done), float(total), message)

    with sessions.use(inp.session_id, f"run_policy {inp.policy}") as live:
        try:  # names of the wrong kind are refused before any policy acts
            check_in_scene(subtask, live.sim.scene_names())
        except InvalidInput as exc:
            raise InvalidInput(exc.message, field=f"subtask.{exc.field}", details=exc.details) from None
        caption(live.sim, f"subtask: {subtask.instruction or subtask.predicate}", f"policy: {inp.policy}")
        rollout = run(live.sim, policy, subtask, inp.max_steps, progress=progress, cancelled=cancelled,
                      record_images_every=inp.record_images_every, finish_steps=inp.finish_steps)
        live.steps += rollout.steps
        undid = _undone(live, subtask.predicate, rollout.success)
    notify = getattr(sessions, "notify", None)
    if callable(notify):
        notify(inp.session_id, "stepped")
    trajectory_id, note = _store(ctx, rollout.trajectory)
    s = rollout.terminal_robot_state
    state = {k: [float(x) for x in s[a:b]] for k, (a, b) in ROBOT_STATE_LAYOUT.items()}
    return RunPolicyResult(
        session_id=inp.session_id, policy=rollout.policy, predicate=subtask.predicate, success=rollout.success,
        steps=rollout.steps, failure_reason=rollout.failure_reason, message=rollout.message,
        blocked_by=rollout.blocked_by, terminal_robot_state=RobotState(**state),
        clipped_actions=rollout.clipped_actions,
        safety=rollout.safety, trajectory_id=trajectory_id, memory_note=note,
        duration_s=round(rollout.duration_s, 3), undid=undid)


def _undone(live: Any, predicate: str, success: bool) -> list[str]:
    """Which of the session's achieved subtask predicates this run undid (checked by the simulator, as
    success is); the ledger then keeps what still holds, plus this subtask's predicate if it succeeded."""
    earlier = [p for p in live.achieved if p != predicate]
    held = [s.satisfied for s in live.sim.evaluate(earlier)] if earlier else []
    undid = [p for p, ok in zip(earlier, held, strict=True) if not ok]
    live.achieved = [p for p, ok in zip(earlier, held, strict=True) if ok] + ([predicate] if success else [])
    return undid


TOOLS = [run_policy]
