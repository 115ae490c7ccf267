"""Evolution tools: report persistent failure, then tune / adapt / refine / update metadata — each
validated on paired seeds before it is kept — and list or roll back any change."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from core.errors import InvalidInput, InvalidState, RoboHarnessError
from core.split import sampled_seeds
from policies.registry import list_policies
from policies.tamp.knowledge import evolved_object_table
from sim.subtasks import Subtask
from sim.types import PERTURBATION_CATEGORIES, Perturbation
from tools.evolution.manager import ChangeStatus, EvolutionManager, Mechanism, StoreName, Stores
from tools.evolution.paired import ValidationSet
from tools.evolution.rules import RuleStore, parse_rule
from tools.evolution.tamp_overlay import open_overlay
from tools.evolution.trigger import (
    category_of,
    failure_report,
    fixture_like,
    is_round,
    learn_grasp_from_memory,
    receptacle_from_shape,
    surface_from_shape,
    type_from_shape,
)
from tools.policy_tools import DEFAULT_MAX_STEPS, MAX_STEPS_BOUND
from tools.registry import tool

SkillName = Literal["pick_place_on", "pick_place_in", "open", "close", "turn_on", "turn_off"]
DEFAULT_VALIDATION_EPISODES = 2


class SubtaskSpec(BaseModel):
    skill: SkillName = Field(description="the subtask's skill")
    obj: str = Field(min_length=1, max_length=128, description="object (or articulated part) name")
    target: str | None = Field(None, max_length=128, description="destination for pick-and-place")
    instruction: str = Field("", max_length=500, description="language form of the subtask")


class ValidationSpec(BaseModel):
    """What to validate on; how is the harness's: its own dev-split seeds, a step budget no shorter than
    run_policy's default, and the keep rule of tools/evolution/validation.py."""

    suite: str = Field(min_length=1, max_length=128, description="suite of the validation task (e.g. libero_goal)")
    task: str = Field(min_length=1, max_length=128, description="task name in that suite")
    policy: str = Field(min_length=1, max_length=128,
                        description="the policy run on the subtask (after the update)")
    subtask: SubtaskSpec = Field(description="the subtask whose goal predicate is the outcome")
    max_steps: int = Field(DEFAULT_MAX_STEPS, ge=DEFAULT_MAX_STEPS, le=MAX_STEPS_BOUND,
                           description="step budget of each run (at least run_policy's default: a budget too "
                                       "short for any run to succeed would show nothing about the update)")
    perturbation: str | None = Field(None, max_length=32,
                                     description="perturbation category in force during validation")
    severity: float = Field(0.5, ge=0.0, le=1.0, description="perturbation severity")
    baseline_policy: str | None = Field(None, max_length=128,
                                        description="routing rules: the policy the rule replaces (before)")

    @model_validator(mode="before")
    @classmethod
    def _harness_seeds(cls, data: Any) -> Any:
        if isinstance(data, dict) and "seeds" in data:
            raise ValueError("the validation seeds are the harness's own (the first dev-split seeds, the same "
                             "for every proposal); remove 'seeds'")
        return data

    def to_set(self, ctx: Any) -> ValidationSet:
        if self.perturbation is not None and self.perturbation not in PERTURBATION_CATEGORIES:
            raise InvalidInput(f"unknown perturbation {self.perturbation!r}; one of "
                               f"{', '.join(PERTURBATION_CATEGORIES)}", field="validation.perturbation")
        sessions = ctx.service("sessions")
        try:  # the one door for tasks: the server's suite registry, never a path
            task = sessions.get_task(self.suite, self.task)
        except RoboHarnessError as exc:
            exc.field = f"validation.{exc.field or 'task'}"
            raise
        st = self.subtask
        pert = Perturbation(self.perturbation, self.severity) if self.perturbation else None
        seeds = tuple(sampled_seeds("dev", validation_episodes(ctx)))
        return ValidationSet(self.suite, task.name, self.policy, Subtask(st.skill, st.obj, st.target, st.instruction),
                             seeds, self.max_steps, pert, self.baseline_policy, task_spec=task,
                             open_sim=sessions.open_sim)


def validation_episodes(ctx: Any) -> int:
    """Paired episodes per validation: the server's setting (ROBOHARNESS_VALIDATION_EPISODES)."""
    try:
        return int(ctx.service("settings").validation_episodes)
    except KeyError:  # a context without server settings (a test's): the default
        return DEFAULT_VALIDATION_EPISODES


class ChangeEntry(BaseModel):
    """One entry of the evolution log; a rolled-back entry also says why (rollback_reason or
    rolled_back_because) and which later changes went with it (also_undone)."""

    model_config = ConfigDict(extra="allow")
    id: int = Field(ge=1, description="change id (pass it to rollback_change)")
    time: float = Field(description="when it was logged, Unix seconds")
    mechanism: Mechanism = Field(description="which evolution mechanism proposed it")
    target: str = Field(description="what it changed: a parameter, an object type, a rule id or a policy")
    reason: str = Field(description="why it was proposed, from the failure evidence")
    evidence: dict[str, Any] = Field(description="what the update was derived from")
    store: StoreName = Field(description="the versioned store it changed")
    store_version_before: int = Field(description="that store's version before the change (rollback returns to it)")
    status: ChangeStatus = Field(description="kept: in force; rejected: validation said no, nothing was written; "
                                             "rolled_back: undone later")
    validation: dict[str, Any] | None = Field(description="the paired test (seeds, success before and after, "
                                                          "p-value), or how a metadata change was checked")
    change: dict[str, Any] = Field(description="the change itself (old and new values)")


class ChangeResult(BaseModel):
    change: ChangeEntry = Field(description="the logged change")
    kept: bool = Field(description="whether the update is in force now")


def _manager(ctx: Any) -> EvolutionManager:

    return EvolutionManager(Stores(ctx.service("params"), RuleStore(), open_overlay(), ctx.service("cards")))


def _result(entry: dict[str, Any]) -> ChangeResult:
    return ChangeResult(change=ChangeEntry.model_validate(entry), kept=entry["status"] == "kept")


# ---- trigger ------------------------------------------------------------------------------------
class FailureInput(BaseModel):
    policy: str = Field(min_length=1, max_length=128, description="the policy that keeps failing")
    skill: SkillName = Field(description="the subtask's skill")
    object_category: str | None = Field(None, max_length=128,
                                        description="object category (e.g. akita_black_bowl); null = any")
    perturbation: str | None = Field(None, max_length=32,
                                     description="context: perturbation category; null = any")
    threshold: int | None = Field(None, ge=1, le=50,
                                  description="failures that count as persistent (default 3)")


class Suggestion(BaseModel):
    mechanism: Mechanism = Field(description="an evolution mechanism that fits this failure")
    text: str = Field(description="why it fits, and which tool proposes it")


class FailureResult(BaseModel):
    persistent: bool = Field(description="true: evolution is warranted; false: keep retrying/rerouting")
    failures_since_success: int = Field(description="failures in this context since its last success")
    threshold: int = Field(description="N used")
    history: list[dict[str, Any]] = Field(description="the failed trajectories from memory, newest first")
    suggestions: list[Suggestion] = Field(description="which mechanisms fit this failure (empty unless persistent)")


@tool("report_persistent_failure", "evolution", FailureInput, FailureResult, read_only=True, idempotent=True)
def report_persistent_failure(inp: FailureInput, ctx: Any) -> FailureResult:
    """Whether a subtask keeps failing in the same context (N failures since its last success), with the
    failure history from memory. Evolution should be triggered only when this says persistent."""

    r = failure_report(ctx.service("memory"), inp.policy, inp.skill, inp.object_category, inp.perturbation,
                       inp.threshold or 3)
    return FailureResult(persistent=r.persistent, failures_since_success=r.failures_since_success,
                         threshold=r.threshold, history=r.history,
                         suggestions=[Suggestion(mechanism=m, text=t) for m, t in r.suggestions])


# ---- parameter tuning ---------------------------------------------------------------------------
class TuneInput(BaseModel):
    name: str = Field(min_length=1, max_length=128,
                      description="parameter name (see list_parameters), e.g. bridge.epsilon")
    direction: Literal["increase", "decrease", "keep"] = Field(description="move one bin on the parameter's grid")
    reason: str = Field(min_length=3, max_length=500, description="why, from the failure evidence")
    validation: ValidationSpec | None = Field(None,
                                              description="paired-seed validation set (required unless keep)")


@tool("tune_parameter", "evolution", TuneInput, ChangeResult, long_running=True)
def tune_parameter(inp: TuneInput, ctx: Any) -> ChangeResult:
    """Parameter tuning by direction only: the parameter moves one bin up or down its grid; the change is
    validated on paired seeds and rolled back automatically if success drops."""
    vs = inp.validation.to_set(ctx) if inp.validation else None
    return _result(_manager(ctx).tune_parameter(inp.name, inp.direction, inp.reason, vs,
                                                ctx.report_progress, ctx.cancelled))


class ParamsInput(BaseModel):
    prefix: str = Field("", max_length=128, description="only parameters whose name starts with this")


class ParamsResult(BaseModel):
    parameters: list[dict[str, Any]] = Field(description="name, value, grid, description")
    version: int = Field(description="parameter-store version")


@tool("list_parameters", "evolution", ParamsInput, ParamsResult, read_only=True, idempotent=True)
def list_parameters(inp: ParamsInput, ctx: Any) -> ParamsResult:
    """The tunable parameters with their current values and grids."""
    params = ctx.service("params")
    rows = [{**s.to_dict(), "value": params.get(s.name)} for s in params.specs(inp.prefix) if "<" not in s.name]
    return ParamsResult(parameters=rows, version=params.version)


# ---- policy adaptation --------------------------------------------------------------------------
class CarriedType(BaseModel):
    """The object a new place target is validated with, when its type is outside the domain too."""

    model_config = ConfigDict(extra="forbid")

    object_type: str = Field(min_length=1, max_length=64, description="its category, e.g. ketchup")
    instance: str = Field(min_length=1, max_length=128, description="its instance in the session, e.g. ketchup_1")


class AdaptInput(BaseModel):
    policy: str = Field(min_length=1, max_length=128,
                        description="the policy to adapt (TAMP supports grasp and add_object_type)")
    kind: Literal["grasp", "add_object_type", "fine_tune"] = Field(
        description="grasp: move a per-object grasp offset; add_object_type: extend the symbolic domain with a "
                    "type learned from other policies' successful rollouts, or, when there are none, from the "
                    "perceived shape of `instance` in session `session_id`; fine_tune: retrain a learned policy")
    object_type: str = Field(min_length=1, max_length=64, description="object category, e.g. ketchup")
    axis: Literal["x", "z"] = Field("z", description="grasp: which offset")
    direction: Literal["increase", "decrease"] = Field("decrease", description="grasp: which way on the grid")
    reason: str = Field(min_length=3, max_length=500, description="why, from the failure evidence")
    validation: ValidationSpec = Field(description="paired-seed validation set")
    session_id: str | None = Field(None, min_length=1, max_length=128,
                                   description="add_object_type: a session in which an instance is perceived")
    instance: str | None = Field(None, max_length=128,
                                 description="add_object_type: that instance, e.g. ketchup_1")
    role: Literal["object", "support", "receptacle"] = Field(
        "object",
        description="add_object_type: 'object' (something to pick up), 'support' (a refused place "
        "target: something to put things on; from its perceived shape, no grasp if wider than the "
        "hand; with `region`, a fixture whose region on it was refused, e.g. a cabinet's top_side) or "
        "'receptacle' (a container object whose region was refused, e.g. a tray); a support or receptacle "
        "whose perceived box, regions and joints are those of a fixture the planner knows gets that fixture's "
        "model (its drawers and their joints included)",
    )
    region: str | None = Field(None, max_length=64, pattern=r"^[a-z][a-z0-9_]*$",
                               description="role receptacle or support: the region's name after the instance, "
                                           "e.g. contain_region, top_side")
    carried: CarriedType | None = Field(
        None, description="role receptacle or support: the object the validation subtask carries there, when the "
                          "planner refuses its type too; that type is added in the same change (from other "
                          "policies' rollouts, else its perceived shape in `session_id`) and the two are "
                          "validated together; a type the domain has gained since is not added again")



def _perceived(inp: AdaptInput, ctx: Any) -> tuple[Any, dict[str, Any], set[str]]:
    """The perceived pose (with its box) of ``inp.instance`` in session ``inp.session_id``, where the
    scene's map puts each region of that instance (by region name; a support region on it must be there),
    and the names of its perceived joints (after the instance's name)."""

    assert inp.instance is not None and inp.session_id is not None
    if category_of(inp.instance) != inp.object_type:
        raise InvalidInput(f"instance {inp.instance!r} is not a {inp.object_type}", field="instance")
    with ctx.service("sessions").use(inp.session_id, "perceived shape") as live:
        seen = live.sim.observe()
        pose = seen.perception.get(inp.instance)
        places = live.sim.region_positions() if inp.region is not None else {}
    prefix = f"{inp.instance}_"
    regions = {name[len(prefix):]: p for name, p in places.items() if name.startswith(prefix)}
    joints = {name[len(prefix):] for name in seen.articulation if name.startswith(prefix)}
    if inp.role == "support" and inp.region is not None and inp.region not in regions:
        raise InvalidInput(f"{inp.instance}_{inp.region} is not a region of the scene's map in session "
                           f"{inp.session_id}", field="region")
    if pose is None:
        raise InvalidInput(f"{inp.instance!r} is not perceived in session {inp.session_id}", field="instance")
    if pose.box is None:
        raise InvalidState(f"perception in session {inp.session_id} reports no shape for {inp.instance}")
    return pose, regions, joints


def _spec_for_type(inp: AdaptInput, ctx: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """The new type's model and its provenance: from other policies' successful rollouts (observed
    interactions), else from the perceived shape of an instance (a geometric prior)."""

    shape_only = inp.role != "object"  # a support or a container: never learned from rollouts
    if shape_only and (inp.session_id is None or inp.instance is None):
        raise InvalidInput(f"a {inp.role} type comes from an instance's perceived shape: pass session_id and instance",
                           field="instance")
    if inp.role == "receptacle" and inp.region is None:
        raise InvalidInput("a receptacle needs the name of its region (e.g. contain_region)", field="region")
    if inp.role == "object" and inp.region is not None:
        raise InvalidInput("region names a place on a support or in a receptacle, not on an object to pick up",
                           field="region")
    pose, regions, joints = _perceived(inp, ctx) if inp.session_id is not None and inp.instance is not None \
        else (None, {}, set())
    if not shape_only:
        try:
            # a round instance (its perceived box) is held on whatever side the hand came from: world frame
            spec = learn_grasp_from_memory(ctx.service("memory"), inp.object_type, exclude_policy=inp.policy,
                                           round_object=pose is not None and is_round(pose.box))
            return spec, {"learned_from": spec["learned_from"]}
        except InvalidState as exc:
            if pose is None:
                raise InvalidState(f"{exc.message}; pass session_id and instance to derive the type from an "
                                   "instance's perceived shape instead") from None
    assert pose is not None and pose.box is not None and inp.instance is not None
    provenance = {"learned_from": 0, "role": inp.role,
                  "from_shape": {"instance": inp.instance, "session_id": inp.session_id, "box": pose.to_dict()["box"]}}
    like = fixture_like(evolved_object_table().fixtures, pose.box, inp.instance, regions, joints) \
        if inp.role != "object" else None
    if like is not None:  # a fixture TAMP knows under another name: its model, drawers and all
        return like[1], {**provenance, "like": like[0]}
    if inp.role == "receptacle":
        assert inp.region is not None
        spec = receptacle_from_shape(inp.object_type, pose.box, inp.instance, inp.region, regions,
                                     pose.position, pose.quaternion)
    elif inp.region is not None:  # a support region on a fixture (its top_side): where the map puts it
        spec = surface_from_shape(inp.object_type, pose.box, pose.position, pose.quaternion, inp.instance,
                                  inp.region, regions[inp.region])
    else:
        spec = type_from_shape(inp.object_type, pose.box, inp.instance, support=shape_only)
    return spec, provenance


def _keeping_support(overlay: dict[str, Any], obj_type: str, spec: dict[str, Any]) -> dict[str, Any]:
    """A grasp for a type the overlay already holds as a support (a ramekin a bowl was stacked on, now to
    be carried itself): the new spec keeps it a support, where things rest on it, as before."""
    old = (overlay.get("objects") or {}).get(obj_type) or {}
    if not old.get("stackable") or spec.get("stackable"):
        return spec
    return {**spec, "stackable": True, "support_height": old["support_height"], "support_radius": old["support_radius"]}


@tool("adapt_policy", "evolution", AdaptInput, ChangeResult, long_running=True)
def adapt_policy(inp: AdaptInput, ctx: Any) -> ChangeResult:
    """Policy adaptation: SIMPACT-like grasp adjustment, or PDDLLM-like extension of the TAMP domain with a
    new object type learned from successful rollouts of other policies (or from an instance's perceived
    shape when none exist). Validated before it is kept."""
    if inp.kind == "fine_tune":
        raise InvalidInput("fine-tuning a learned policy through a tool is not offered: retrain it with "
                           "`roboharness train NAME` on the new rollouts and validate with the benchmark", field="kind")
    if inp.policy != "tamp":
        raise InvalidInput(f"{inp.kind} adaptation applies to the TAMP planner, not {inp.policy!r}", field="policy")
    m = _manager(ctx)
    vs = inp.validation.to_set(ctx)
    if inp.kind == "grasp":
        return _result(m.adapt_grasp(inp.object_type, inp.axis, inp.direction, inp.reason, vs,
                                     ctx.report_progress, ctx.cancelled))
    if inp.carried is not None:
        _check_carried(inp, inp.carried)
    spec, evidence = _spec_for_type(inp, ctx)
    if inp.role == "object":
        spec = _keeping_support(m.s.overlay.state, inp.object_type, spec)
    also: tuple[tuple[str, dict[str, Any], str], ...] = ()
    if inp.carried is not None and inp.carried.object_type in evolved_object_table().objects:
        # learned since the caller last read the card (another worker sharing the store): the target alone
        evidence = {**evidence, "carried": {"object_type": inp.carried.object_type, "already_in_domain": True}}
    elif inp.carried is not None:
        carried = _spec_for_type(inp.model_copy(update={
            "object_type": inp.carried.object_type, "instance": inp.carried.instance, "role": "object",
            "region": None, "carried": None}), ctx)
        also = ((inp.carried.object_type, _keeping_support(m.s.overlay.state, inp.carried.object_type, carried[0]),
                 "objects"),)
        evidence = {**evidence, "carried": {"object_type": inp.carried.object_type, **carried[1]}}
    return _result(m.extend_domain(inp.object_type, spec, inp.reason, vs, evidence, ctx.report_progress,
                                   ctx.cancelled, section="fixtures" if inp.region is not None else "objects",
                                   also=also))


def _check_carried(inp: AdaptInput, carried: CarriedType) -> None:
    """A joint proposal names a place target and, as ``carried``, an object outside the domain too."""
    if inp.role == "object":
        raise InvalidInput("carried goes with a place target (role receptacle or support)", field="carried")
    if carried.object_type == inp.object_type:
        raise InvalidInput("carried names the object taken there, not the target itself", field="carried.object_type")
    if inp.session_id is None:
        raise InvalidInput("a joint proposal derives both types in a session: pass session_id", field="session_id")


# ---- harness refinement -------------------------------------------------------------------------
class RuleInput(BaseModel):
    rule: dict[str, Any] = Field(
        description="declarative rule: {id, description, when: {skill, object, perturbation, "
        "input_quality_ok}, prefer | avoid: policy, weight}. Data only, never code"
    )
    reason: str = Field(min_length=3, max_length=500, description="why, from the failure evidence")
    validation: ValidationSpec = Field(description="paired seeds: the preferred policy (after) vs baseline_policy "
                                                   "(before) on the rule's subtask")


@tool("propose_routing_rule", "evolution", RuleInput, ChangeResult, long_running=True)
def propose_routing_rule(inp: RuleInput, ctx: Any) -> ChangeResult:
    """Harness refinement: add a declarative routing rule (e.g. under camera perturbation prefer tamp for
    pick-and-place). Validated on paired seeds (rule's policy vs the baseline) before it is kept."""

    rule = parse_rule(inp.rule, list_policies())
    if rule.prefer and inp.validation.policy != rule.prefer:
        raise InvalidInput("validation.policy must be the policy the rule prefers", field="validation.policy")
    if not inp.validation.baseline_policy:
        raise InvalidInput("validation.baseline_policy: the policy routing would pick without the rule",
                           field="validation.baseline_policy")
    return _result(_manager(ctx).add_rule(rule, inp.reason, inp.validation.to_set(ctx), ctx.report_progress,
                                          ctx.cancelled))


class RulesResult(BaseModel):
    rules: list[dict[str, Any]] = Field(description="routing rules in force")
    version: int = Field(description="rule-store version")


@tool("list_routing_rules", "evolution", ParamsInput, RulesResult, read_only=True, idempotent=True)
def list_routing_rules(inp: ParamsInput, ctx: Any) -> RulesResult:
    """The routing rules in force (harness refinement results)."""

    store = RuleStore()
    return RulesResult(rules=[r for r in store.rules() if r["id"].startswith(inp.prefix)], version=store.doc.version)


# ---- metadata update ----------------------------------------------------------------------------
class MetadataInput(BaseModel):
    policy: str = Field(min_length=1, max_length=128, description="the policy whose card is revised")
    reason: str = Field(min_length=3, max_length=500, description="why now")
    min_trials: int = Field(3, ge=1, le=100,
                            description="contexts with fewer rollouts are not called boundaries")


@tool("update_policy_metadata", "evolution", MetadataInput, ChangeResult)
def update_policy_metadata(inp: MetadataInput, ctx: Any) -> ChangeResult:
    """Metadata update: revise a card's statistics and capability boundaries (objects, scenes, perturbations
    where it fails) from the outcomes recorded in memory. Versioned and reversible."""
    memory = ctx.service("memory")
    per_skill: dict[str, dict[str, Any]] = {}
    for st in memory.statistics(policy=inp.policy, group_by=("policy", "skill")):
        per_skill[st.group["skill"]] = {"attempts": st.trials, "successes": st.successes,
                                        "success_rate": st.successes / st.trials if st.trials else None,
                                        "source": "memory store statistics"}
    boundaries: dict[str, list[str]] = {}
    for col in ("objects", "scene", "perturbation"):
        for st in memory.statistics(policy=inp.policy, group_by=("policy", "skill", col)):
            if st.trials >= inp.min_trials and st.successes / st.trials < 0.3:
                boundaries.setdefault(st.group["skill"], []).append(f"{col}={st.group[col]}")
    return _result(_manager(ctx).update_metadata(inp.policy, per_skill, boundaries, inp.reason))


# ---- history and rollback -----------------------------------------------------------------------
class ChangesResult(BaseModel):
    changes: list[ChangeEntry] = Field(description="every evolution change, oldest first")


class EmptyInput(BaseModel):
    pass


@tool("list_evolution_changes", "evolution", EmptyInput, ChangesResult, read_only=True, idempotent=True)
def list_evolution_changes(inp: EmptyInput, ctx: Any) -> ChangesResult:
    """The full evolution history: each proposed update, its validation and whether it was kept."""
    return ChangesResult(changes=[ChangeEntry.model_validate(c) for c in _manager(ctx).changes()])


class RollbackInput(BaseModel):
    change_id: int = Field(ge=1, le=2**31 - 1, description="id from list_evolution_changes")
    reason: str = Field(min_length=3, max_length=500, description="why")


@tool("rollback_change", "evolution", RollbackInput, ChangeResult, destructive=True)
def rollback_change(inp: RollbackInput, ctx: Any) -> ChangeResult:
    """Undo a kept change exactly (its store returns to the version before it; later changes to the
    same store are undone too and marked so)."""
    entry = _manager(ctx).rollback(inp.change_id, inp.reason)
    return ChangeResult(change=ChangeEntry.model_validate(entry), kept=False)


TOOLS = [report_persistent_failure, tune_parameter, list_parameters, adapt_policy, propose_routing_rule,
         list_routing_rules, update_policy_metadata, list_evolution_changes, rollback_change]
