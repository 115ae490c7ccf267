"""The understanding checks as tools. Each returns raw values, a normalised score in [0, 1], a verdict
with the threshold used (read from the parameter store) and its evidence."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field

from bridge.distribution import SupportVerdict
from bridge.targets import score_state
from core.errors import InvalidInput, InvalidState, NoAdmissibleTarget, NotFound, UnknownPolicy
from memory_store.encoders import shared_text_encoder
from tools.bridge_tools import distribution_for
from tools.registry import tool
from tools.understanding import context as cx
from tools.understanding import pose as ps
from tools.understanding import quality as qa
from tools.understanding import references as rf
from tools.understanding import scene as sc

_CAMERAS = ("agentview", "wrist")
ImageVerdict = Literal["ok", "poor"]
PoseVerdict = Literal["stable", "uncertain"]
VisualVerdict = Literal["in_distribution", "unfamiliar"]
SemanticVerdict = Literal["match", "mismatch"]
CompatibilityVerdict = Literal[SupportVerdict, Literal["no_memory"]]


def _observe(ctx: Any, session_id: str, cameras: tuple[str, ...] = (), size: int = 128) -> Any:
    with ctx.service("sessions").use(session_id, "understanding check") as live:
        return live.sim.observe(cameras, size=size)


def _memory(ctx: Any) -> Any | None:
    """The memory service if this server has one (input quality without memory uses absolute metrics)."""
    if "memory" not in ctx.factories:
        return None
    return ctx.service("memory")


def _camera(name: str) -> str:
    if name not in _CAMERAS:
        raise InvalidInput(f"camera must be one of {_CAMERAS}, got {name!r}", field="camera")
    return name


# ---- input quality ------------------------------------------------------------------------------
class InputQualityInput(BaseModel):
    session_id: str = Field(min_length=1, max_length=128,
                            description="episode session whose current camera image is assessed")
    camera: Literal["agentview", "wrist"] = Field("agentview", description="camera: agentview (scene) or wrist")


class InputQualityResult(BaseModel):
    raw: dict[str, float] = Field(description="mean_grey, under/over_exposed_fraction, laplacian_variance, "
                                              "contrast_std, entropy_bits, noise_sigma; with a reference also "
                                              "z_log_mean_red/green/blue, z_log_contrast (signed shifts from the "
                                              "camera's nominal frames), reference_z_max, reference_frames")
    components: dict[str, float] = Field(description="each metric normalised to [0, 1], 1 = good; 'reference' "
                                                     "(consistency with the camera's nominal frames) when known")
    weights: dict[str, float] = Field(description="weights of the components in the score")
    score: float = Field(description="weighted quality score in [0, 1]")
    threshold: float = Field(description="score below which the image is judged unreliable")
    verdict: ImageVerdict = Field(description="ok: the score is at or above the threshold; poor: below it")
    reference: str = Field("none", description="what the frame was compared with: 'memory: N nominal frames of "
                                                "<suite>/<task> (M trajectories)' or 'none' (absolute metrics only)")


def quality_config(params: Any) -> qa.QualityConfig:
    p = "understanding.quality."
    return qa.QualityConfig(
        under_level=int(params.get(p + "under_level")), over_level=int(params.get(p + "over_level")),
        sharpness_ref=float(params.get(p + "sharpness_ref")), noise_ref=float(params.get(p + "noise_ref")),
        reference_floor=float(params.get(p + "reference_floor")),
        reference_tolerance=float(params.get(p + "reference_tolerance")),
        weights=qa.QualityWeights(*(float(params.get(p + "w_" + k))
                                    for k in ("exposure", "sharpness", "contrast", "entropy", "noise", "reference"))))


@tool("check_input_quality", "understanding", InputQualityInput, InputQualityResult, read_only=True, idempotent=True)
def check_input_quality(inp: InputQualityInput, ctx: Any) -> InputQualityResult:
    """Is the camera image reliable enough to act on? Exposure, sharpness, contrast, entropy, noise —
    and, when memory holds nominal frames of this camera in this scene, the shift in exposure, colour
    and contrast from them (a lighting change is invisible to absolute metrics).

    A 'poor' verdict means a vision policy is likely to misread the scene (dark, washed out,
    re-lit, blurred or noisy frame): prefer a policy that relies on perception poses, or re-observe.
    """
    params = ctx.service("params")
    cfg = quality_config(params)
    camera = _camera(inp.camera)
    match, where = None, "none"
    store = _memory(ctx) if camera == rf.MEMORY_CAMERA else None
    if store is not None:
        with ctx.service("sessions").use(inp.session_id, "input quality") as live:
            suite, task = live.task.suite, live.task.name
        match = rf.nominal_scene_reference(
            store, suite, task, int(params.get("understanding.quality.reference_frames"))
        )
        if match is not None:
            where = (f"memory: {match.reference.n} nominal frames of {suite}/{task} "
                     f"({match.trajectories} trajectories)")
    image = _observe(ctx, inp.session_id, (camera,)).images[camera]
    view = None
    if match is not None:  # the same view at the size of memory's frames, for the photometric shift
        view = image if match.size == image.shape[0] else \
            _observe(ctx, inp.session_id, (camera,), size=match.size).images[camera]
    raw, comp, score = qa.assess(image, cfg, match.reference if match else None, view)
    thr = float(params.get("understanding.quality_threshold"))
    weights = {k: v for k, v in cfg.weights.__dict__.items() if k in comp}
    return InputQualityResult(raw=raw, components=comp, weights=weights, score=score,
                              threshold=thr, verdict="ok" if score >= thr else "poor", reference=where)


# ---- pose uncertainty ---------------------------------------------------------------------------
class PoseUncertaintyInput(BaseModel):
    session_id: str = Field(min_length=1, max_length=128,
                            description="episode session whose perception is sampled")
    window: int | None = Field(None, ge=2, le=100, description="perception outputs in the window "
                                                               "(default: parameter understanding.pose_window)")
    objects: list[str] = Field(default_factory=list, max_length=64,
                               description="objects to report (default: all perceived)")


class ObjectUncertainty(BaseModel):
    name: str = Field(description="object name")
    n: int = Field(description="estimates in the window")
    mean_position: list[float] = Field(description="mean estimated position, m")
    position_variance: list[float] = Field(description="per-axis variance, m²")
    position_std: float = Field(description="sqrt(trace of the position covariance), m")
    rotation_std: float = Field(description="RMS angle of the estimates from their mean orientation, rad")
    drift: float = Field(description="distance between the means of the window halves, m (motion, not noise)")
    score: float = Field(description="stability in [0, 1]: 1 still, 0.5 at the threshold")
    verdict: PoseVerdict = Field(description="stable: position std at or below the threshold; else uncertain")


class PoseUncertaintyResult(BaseModel):
    objects: list[ObjectUncertainty] = Field(description="per object, least stable first")
    threshold: float = Field(description="position std (m) above which an estimate is 'uncertain'")
    window: int = Field(description="perception outputs used")
    score: float = Field(description="the least stable object's score")
    verdict: PoseVerdict = Field(description="stable if every object is stable, else uncertain")


@tool("check_pose_uncertainty", "understanding", PoseUncertaintyInput, PoseUncertaintyResult, read_only=True)
def check_pose_uncertainty(inp: PoseUncertaintyInput, ctx: Any) -> PoseUncertaintyResult:
    """How stable are the estimated object poses? Mean and variance over a sliding window of perception.

    The window is built from repeated perception readings of the current scene (no robot motion).
    'uncertain' objects have jittering pose estimates: a planner that trusts poses (TAMP) may miss
    them; prefer a closed-loop visual policy or approach more carefully.
    """
    params = ctx.service("params")
    n = inp.window or int(params.get("understanding.pose_window"))
    thr = float(params.get("understanding.pose_std_threshold"))
    with ctx.service("sessions").use(inp.session_id, "pose uncertainty") as live:
        window = [live.sim.observe().perception for _ in range(n)]
    stats = ps.pose_statistics(window)
    if inp.objects:
        missing = [o for o in inp.objects if o not in stats]
        if missing:

            raise NotFound(missing[0], stats, field="objects")
        stats = {k: stats[k] for k in inp.objects}
    rows = []
    for s in stats.values():
        score = ps.stability_score(s.position_std, thr)
        rows.append(ObjectUncertainty(name=s.name, n=s.n, mean_position=[float(v) for v in s.mean_position],
                                      position_variance=[float(v) for v in s.position_variance],
                                      position_std=s.position_std, rotation_std=s.rotation_std, drift=s.drift,
                                      score=score, verdict="stable" if s.position_std <= thr else "uncertain"))
    rows.sort(key=lambda r: r.score)
    return PoseUncertaintyResult(objects=rows, threshold=thr, window=n, score=rows[0].score,
                                 verdict="stable" if all(r.verdict == "stable" for r in rows) else "uncertain")


# ---- visual context -----------------------------------------------------------------------------
class VisualContextInput(BaseModel):
    session_id: str = Field(min_length=1, max_length=128,
                            description="episode session whose current camera image is compared")
    camera: Literal["agentview", "wrist"] = Field("agentview", description="camera: agentview or wrist")
    policies: list[str] = Field(default_factory=list, max_length=32,
                                description="policies to compare (default: all in memory)")
    top_k: int = Field(5, ge=1, le=100,
                       description="a policy's similarity is the mean of its top-k node cosines")


class PolicySimilarity(BaseModel):
    policy: str = Field(description="policy name")
    score: float = Field(description="similarity (mean of top-k cosines)")
    best: float = Field(description="highest single cosine")
    n_reference: int = Field(description="reference items: the policy's memory nodes with images (visual: the "
                                         "layout stage compares the understanding.visual.layout_candidates "
                                         "nearest of them by scene-CNN cosine) or its card texts (semantic)")
    evidence: list[dict[str, Any]] = Field(description="nearest memory nodes / best-matching texts with cosines")


class VisualContext(PolicySimilarity):
    verdict: VisualVerdict = Field(description="in_distribution: score at or above the threshold; else unfamiliar")


class SemanticContext(PolicySimilarity):
    verdict: SemanticVerdict = Field(description="match: score at or above the threshold; else mismatch")


class VisualContextResult(BaseModel):
    per_policy: list[VisualContext] = Field(description="policies, most similar first")
    threshold: float = Field(description="similarity at or above which the verdict is in_distribution")


class SemanticContextResult(BaseModel):
    per_policy: list[SemanticContext] = Field(description="policies, most similar first")
    threshold: float = Field(description="similarity at or above which the verdict is match")


@tool("check_visual_context", "understanding", VisualContextInput, VisualContextResult, read_only=True,
      idempotent=True)
def check_visual_context(inp: VisualContextInput, ctx: Any) -> VisualContextResult:
    """Does the current scene look like what each policy has seen? Camera image vs each policy's memory.

    Compares the image with the nodes of each policy's training/rollout trajectories on two things:
    the memory's scene embedding (which scene it is) and a layout descriptor (where the edges are:
    moves with the camera viewpoint and the background). A low score (unfamiliar viewpoint,
    background or lighting) warns that a vision-based policy is outside its training distribution.
    """
    camera = _camera(inp.camera)
    store = ctx.service("memory")
    params = ctx.service("params")
    w_layout = float(params.get("understanding.visual.w_layout"))
    nodes = rf.policy_nodes(store, inp.policies)
    if not nodes:  # valid input, but nothing remembered to compare with: a state of the memory, not the call
        raise InvalidState("memory holds no policy executions with images to compare against; record "
                           "rollouts first (`roboharness memory seed`)")
    size = rf.memory_image_size(store, nodes) if w_layout > 0 else None
    img = _observe(ctx, inp.session_id, (camera,), size=size or 128).images[camera]
    q_cnn = store.visual_encoder.encode([img])
    q = cx.visual_vectors(q_cnn, rf.LAYOUT.encode([img]), w_layout)[0]
    refs = rf.combined_references(store, nodes, q_cnn[0], w_layout,
                                  int(params.get("understanding.visual.layout_candidates")))
    thr = float(params.get("understanding.visual_threshold"))
    rows = [VisualContext(policy=s.policy, score=s.similarity, best=s.best, n_reference=len(nodes[s.policy][1]),
                          verdict="in_distribution" if s.similarity >= thr else "unfamiliar",
                          evidence=[{"node_id": nid, "cosine": c} for nid, c in s.nearest])
            for s in cx.similarity_by_policy(q, refs, top_k=inp.top_k)]
    return VisualContextResult(per_policy=rows, threshold=thr)


# ---- semantic context ---------------------------------------------------------------------------
class SemanticContextInput(BaseModel):
    instruction: str = Field(min_length=1, max_length=500,
                             description="the task instruction or the subtask to route")
    subtasks: list[str] = Field(default_factory=list, max_length=32,
                                description="candidate subtasks; each counts by its best match")
    policies: list[str] = Field(default_factory=list, max_length=32,
                                description="policies to compare (default: every card)")


@tool("check_semantic_context", "understanding", SemanticContextInput, SemanticContextResult, read_only=True,
      idempotent=True)
def check_semantic_context(inp: SemanticContextInput, ctx: Any) -> SemanticContextResult:
    """Which policy's language fits this instruction? Text embedding vs each card's summary, skills and training tasks.

    A 'match' says the policy was built or trained for tasks described like this one; paraphrases
    score close to the original, out-of-competence requests score low for every policy.
    """

    cards = ctx.service("cards")
    names = cards.names()
    for p in inp.policies:
        if p not in names:
            raise UnknownPolicy(p, names, field="policies")
    chosen = inp.policies or names
    enc = shared_text_encoder()
    refs = {}
    for name in chosen:
        texts = cx.card_texts(cards.get(name))
        refs[name] = (enc.encode(texts) if texts else np.zeros((0, enc.dim)), texts)
    q = enc.encode([inp.instruction, *inp.subtasks])
    thr = float(ctx.service("params").get("understanding.semantic_threshold"))
    rows = [SemanticContext(policy=s.policy, score=s.similarity, best=s.best, n_reference=s.n_reference,
                            verdict="match" if s.similarity >= thr else "mismatch",
                            evidence=[{"text": t, "cosine": c} for t, c in s.nearest])
            for s in cx.similarity_by_policy(q, refs, top_k=2)]
    return SemanticContextResult(per_policy=rows, threshold=thr)


# ---- state–policy compatibility -----------------------------------------------------------------
class CompatibilityInput(BaseModel):
    session_id: str = Field(min_length=1, max_length=128,
                            description="episode session whose current robot state is scored")
    instruction: str = Field(min_length=1, max_length=500,
                             description="the subtask the candidate policies would run next")
    policies: list[str] = Field(min_length=1, max_length=32,
                                description="candidate policies to score the state against")


class PolicyCompatibility(BaseModel):
    policy: str = Field(description="policy name")
    score: float = Field(description="exp(−d/ε) in (0, 1]; 0.37 at the support boundary")
    support_distance: float = Field(description="distance of the robot state to the policy's nearest memory state")
    progress_score: float = Field(description="f_score of the state relative to the retrieved anchors")
    verdict: CompatibilityVerdict = Field(description="in_distribution: within the threshold of the policy's memory "
                                                      "states; out_of_distribution: farther; no_memory: no region "
                                                      "could be built (detail says why)")
    threshold: float = Field(description="accepted support distance (accept_support · ε)")
    detail: str = Field("", description="why no region could be built, if so")


class CompatibilityResult(BaseModel):
    per_policy: list[PolicyCompatibility] = Field(description="candidates, most compatible first")


@tool("check_state_compatibility", "understanding", CompatibilityInput, CompatibilityResult, read_only=True)
def check_state_compatibility(inp: CompatibilityInput, ctx: Any) -> CompatibilityResult:
    """Is the robot's current state one each candidate policy is known to start from? (Memory Bridge region.)

    For each policy it builds the Memory Bridge's region from that policy's successful trajectories
    for the instruction and scores the current joint configuration and end-effector pose against it.
    out_of_distribution means: bridge first (build_bridge) or pick another policy.
    """

    params = ctx.service("params")
    rows = []
    for policy in inp.policies:
        try:
            dist, s_t, cfg = distribution_for(ctx, inp.session_id, policy, inp.instruction)
        except NoAdmissibleTarget as exc:
            rows.append(PolicyCompatibility(policy=policy, score=0.0, support_distance=float("inf"),
                                            progress_score=0.0, verdict="no_memory",
                                            threshold=float(params.get("bridge.epsilon")), detail=exc.message))
            continue
        c = score_state(dist, s_t, cfg.accept_support)
        rows.append(PolicyCompatibility(policy=policy, score=c.normalised, support_distance=c.support_distance,
                                        progress_score=c.progress_score, verdict=c.verdict, threshold=c.threshold,
                                        detail=""))
    rows.sort(key=lambda r: -r.score)
    return CompatibilityResult(per_policy=rows)


# ---- scene description --------------------------------------------------------------------------
class DescribeSceneInput(BaseModel):
    session_id: str = Field(min_length=1, max_length=128,
                            description="episode session to describe (from perception only)")


class SceneObjectOut(BaseModel):
    name: str = Field(description="object name, as subtasks name it")
    category: str = Field(description="the name without its index, e.g. akita_black_bowl")
    noun: str = Field(description="the head noun referring expressions use, e.g. bowl")
    position: list[float] = Field(description="estimated position x y z, metres (perception noise included)")
    quaternion: list[float] = Field(description="estimated orientation x y z w")
    lateral: sc.Lateral | None = Field(description="left / middle / right within its category (null if alone)")
    depth: sc.Depth | None = Field(description="behind / middle / front within its category (null if alone)")
    on: str | None = Field(description="the object or region it rests on, if any")
    inside: str | None = Field(description="the object or region it is inside, if any")
    box: list[list[float]] | None = Field(None, description="lowest and highest corner of its perceived extent "
                                                            "about its position, m, upright frame (null without "
                                                            "a shape): what 'the larger bowl' is grounded on")


class TableOut(BaseModel):
    name: str = Field(description="the table's body, e.g. living_room_table")
    position: list[float] = Field(description="its origin, metres (perception noise included)")
    box: list[list[float]] | None = Field(None, description="its perceived extent about the origin, m")


class RegionOut(BaseModel):
    name: str = Field(description="region name, e.g. wooden_cabinet_1_top_region")
    owner: str = Field(description="the fixture or object it belongs to ('' for a table zone)")
    kind: sc.PartKind | None = Field(description="the articulated part behind it (drawer, door, knob), if any")
    level: sc.Level | None = Field(description="a drawer's level")
    state: sc.PartState | None = Field(description="the part's state by its fixture's own model, if it has a part")
    leaning: sc.Leaning | None = Field(None, description="a drawer's coarse state by travel (open past the "
                                                         "open threshold, closed within 1 cm)")
    position: list[float] | None = Field(description="where it is, metres (null if unknown)")
    sweep: list[list[float]] | None = Field(None, description="a drawer region's sweep, as its part's (see parts)")


class PartOut(BaseModel):
    joint: str = Field(description="the joint's name in the simulator")
    owner: str = Field(description="the fixture the joint belongs to")
    kind: sc.PartKind = Field(description="drawer, door, knob or another joint")
    level: sc.Level | None = Field(description="a drawer's level")
    value: float = Field(description="the joint's estimated value (m for a slide, rad for a hinge)")
    state: sc.PartState = Field(description="open/closed/on/off by the fixture's own model, partly_* between")
    region: str | None = Field(description="the region it opens or closes (drawers)")
    leaning: sc.Leaning | None = Field(None, description="a drawer's coarse state by travel")
    sweep: list[list[float]] | None = Field(
        None, description="a drawer's sweep: 4 table-plane corners [x, y] of where it is when pulled all the way "
                          "out (from its fixture's box and its slide's axis and range); what stands there, below "
                          "the drawer, is in its way once it opens")


class DescribeSceneResult(BaseModel):
    objects: list[SceneObjectOut] = Field(description="perceived objects with their labels and support relations")
    regions: list[RegionOut] = Field(description="named regions with the state of the part behind them")
    articulated: dict[str, sc.PartState] = Field(description="drawer region or fixture -> its state, by the "
                                                             "fixture's own model of its states")
    parts: list[PartOut] = Field(description="articulated joints with raw values and states")
    relations: list[tuple[str, sc.Relation, str]] = Field(description="[subject, relation, object]")
    table: TableOut | None = Field(None, description="the table the scene is set on; what 'the centre of the "
                                                     "table' is measured from (null if the scene has none)")
    conventions: str = Field(description="how spatial words are meant")


@tool("describe_scene", "understanding", DescribeSceneInput, DescribeSceneResult, read_only=True, idempotent=True)
def describe_scene_tool(inp: DescribeSceneInput, ctx: Any) -> DescribeSceneResult:
    """Objects with estimated poses and their spatial relations, and open/closed parts, from perception only.

    Use it to ground referring expressions: each object has a lateral (left/middle/right) and depth
    (front/middle/behind) label within its category, so "the middle bowl" is the bowl with lateral
    = middle; "the remaining bowls" are the bowls not yet handled; "the already-open drawer" is the
    drawer region whose state is open. Poses carry the session's perception noise.
    """
    params = ctx.service("params")
    with ctx.service("sessions").use(inp.session_id, "describe_scene") as live:
        obs = live.sim.observe()
        regions = live.sim.region_names()
        places = live.sim.region_positions()
        model = live.sim.articulation_model()
        geometry = live.sim.articulation_geometry()
        table = live.sim.table()
    desc = sc.describe_scene(
        obs.perception,
        obs.articulation,
        regions,
        region_positions=places,
        articulation_model=model,
        articulation_geometry=geometry,
        middle_tolerance=float(params.get("understanding.scene.middle_tolerance")),
        open_threshold=float(params.get("understanding.scene.open_threshold")),
    )
    articulated = {(a.region or a.owner): a.state for a in desc.articulated}
    return DescribeSceneResult(
        objects=[SceneObjectOut(**o.to_dict()) for o in desc.objects.values()],
        regions=[RegionOut(**r) for r in desc.regions], articulated=articulated,
        parts=[PartOut(**a.to_dict()) for a in desc.articulated], relations=desc.relations,
        table=None if table is None else TableOut(name=table.name, **{k: v for k, v in table.to_dict().items()
                                                                     if k in ("position", "box")}),
        conventions="LIBERO's convention (its agentview camera faces the robot across the table): left = −y, "
                    "right = +y, front = toward the camera (+x), behind = toward the robot (−x)")


class ResolveInput(BaseModel):
    session_id: str = Field(min_length=1, max_length=128, description="episode session whose scene is used")
    expression: str = Field(min_length=1, max_length=500,
                            description="e.g. 'the middle bowl', 'the already-open drawer'")
    exclude: list[str] = Field(default_factory=list, max_length=64,
                               description="objects already handled ('remaining' leaves them out)")


class ResolveResult(BaseModel):
    names: list[str] = Field(description="object or region names the expression refers to")
    ambiguous: bool = Field(description="true if a singular expression matched zero or several things")
    rule: str = Field(description="how it was resolved")


@tool("resolve_reference", "understanding", ResolveInput, ResolveResult, read_only=True, idempotent=True)
def resolve_reference(inp: ResolveInput, ctx: Any) -> ResolveResult:
    """Resolve a referring expression ('the middle bowl', 'the remaining bowls', 'the side bowl',
    'the already-open drawer', 'the bowl on the plate') to object or region names in the current scene."""
    params = ctx.service("params")
    with ctx.service("sessions").use(inp.session_id, "resolve_reference") as live:
        obs = live.sim.observe()
    desc = sc.describe_scene(obs.perception, obs.articulation,
                             middle_tolerance=float(params.get("understanding.scene.middle_tolerance")),
                             open_threshold=float(params.get("understanding.scene.open_threshold")))
    r = sc.resolve(desc, inp.expression, inp.exclude)
    return ResolveResult(names=r.names, ambiguous=r.ambiguous, rule=r.rule)


TOOLS = [check_input_quality, check_pose_uncertainty, check_visual_context, check_semantic_context,
         check_state_compatibility, describe_scene_tool, resolve_reference]
