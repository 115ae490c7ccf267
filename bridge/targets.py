"""The Memory Bridge (paper §3.2.2, App. B.2), stage 3: from the next policy's region to a handoff target.

Stages 1–2 (anchors → expanded states → f_score and the support region R_conf) are
``bridge.distribution``; its public names are re-exported here, so
``bridge.targets`` stays the one import for the whole algorithm.

3. **Target selection** — sample candidates around S_ret (seeded), keep those in
   R_conf ∩ S_plan with f_score ≥ 0 and an open hand, choose s* = argmax f_score(s) −
   λ_motion·C_motion(s_t, s), and check the straight path s_t → s* with the feasibility test
   (falling back to the next best).

Two rules the paper leaves implicit, both measured on the roboharness_lh handoffs:

- **No bridge needed**: when s_t is already in R_conf with f_score(s_t) ≥ 0 (at or ahead of the
  anchors: the bar every target must pass), the plan is s* = s_t with ``needed = False`` and the
  executor moves nothing. Moving the arm costs what the objective does not see (execution error,
  contact with the scene), so a bridge must never replace a start the next policy's memory already
  accepts. The nearest-target baseline stays when s_t is in R_conf.
- **The hand is open at the target** (``hand_closed`` rejection): a memory state with the fingers
  shut is one where the next policy was holding its object (TAMP carrying the bowl on lh01). The
  bridge moves the arm; it cannot put the object in the hand, so such a state is not one the next
  policy will ever start from; and the executor keeps a closed target's hand shut while it moves, so
  it left the drawer handle on lh01 still in hand (the drawer ended shut on 4/4 seeds, TAMP then
  refused: no open drawer to place into).

Everything here is numpy over plain arrays: the store, the simulator and the server are adapters
(``bridge.execution``, ``tools.bridge_tools``). Failures raise
:class:`core.errors.NoAdmissibleTarget` naming the constraint that emptied the candidate set.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bridge.constraints import (
    FeasibilityCheck,
    JointSpaceCost,
    MotionCost,
    PandaFeasibility,
    path_rejection,
)
from bridge.distribution import (
    AnchorWindow,
    BridgeConfig,
    Compatibility,
    SpatialDistribution,
    build_distribution,
    canonical_quaternions,
    expand_anchors,
    quaternion_reference,
    score_state,
)
from bridge.estimators import ProgressEstimator
from core.errors import InvalidInput, NoAdmissibleTarget
from sim.types import ROBOT_STATE_LAYOUT

__all__ = [
    "CLOSED_HAND", "AnchorEvidence", "AnchorWindow", "BridgeConfig", "BridgePlan", "Compatibility",
    "SpatialDistribution", "build_bridge", "build_distribution", "canonical_quaternions", "expand_anchors",
    "hand_closed", "quaternion_reference", "sample_candidates", "score_state", "select_target",
]

_P = slice(*ROBOT_STATE_LAYOUT["eef_pos"])
_R = slice(*ROBOT_STATE_LAYOUT["eef_quat"])
_G = slice(*ROBOT_STATE_LAYOUT["gripper"])
CLOSED_HAND = 0.02  # mean |finger joint| (m) below which the hand counts as shut (0.04 = fully open)


def hand_closed(states: NDArray[np.float64]) -> NDArray[np.bool_]:
    """(n,) bool: the fingers are nearly shut. All False for states without the gripper components."""
    s = np.atleast_2d(np.asarray(states, dtype=float))
    if s.shape[1] < _G.stop:
        return np.zeros(len(s), bool)
    closed: NDArray[np.bool_] = np.mean(np.abs(s[:, _G]), axis=1) < CLOSED_HAND
    return closed


def sample_candidates(dist: SpatialDistribution, n: int, scale: float, rng: np.random.Generator) -> NDArray[np.float64]:
    """S_ret itself plus ``n`` Gaussian perturbations of random S_ret states.

    Per-component σ = scale·ε/√d, so a perturbation's expected norm is about scale·ε: most samples stay
    inside R_conf and explore it. Quaternions are renormalized; the fingers keep the base state's opening.
    With a calibrated arm model (``dist.kinematics``) only the joints are perturbed and
    the grip-site pose is recomputed from the joints, so every candidate is a state the robot can be
    in — independent perturbations of q and of the pose describe no robot, and the executed state
    then misses the claimed support distance (see ``bridge.kinematics``).
    """
    d = dist.states.shape[1]
    base = dist.states[rng.integers(0, len(dist.states), size=n)]
    noise = rng.normal(size=(n, d)) * (scale * dist.epsilon / np.sqrt(d))
    if d >= _G.stop:
        # The hand keeps its memory state's opening. Perturbed fingers made targets the robot's hand
        # was never in (one finger at 0, the other open), the ranking model read a closing hand as
        # progress, and the bridge then closed the hand on nothing before the next policy started
        # (lh07 and lh01 with the retrained policies, measured: B failed from those targets).
        noise[:, _G] = 0.0
    if dist.kinematics is not None:
        noise[:, _P] = 0.0
        noise[:, _R] = 0.0
    noisy = base + noise
    if dist.kinematics is not None:
        noisy = dist.kinematics.complete(noisy, dist.quat_ref)
    elif d >= _R.stop:
        q = noisy[:, _R]
        noisy[:, _R] = q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-9)
    return np.concatenate([dist.states, noisy])


@dataclass(frozen=True)
class AnchorEvidence:
    node_id: str
    trajectory_id: str
    similarity: float
    policy: str
    n_expanded: int


@dataclass
class BridgePlan:
    """The chosen handoff target s* and everything that justifies it."""

    target_state: NDArray[np.float64]
    target_score: float
    support_distance: float
    motion_cost: float
    objective: float
    current_state: NDArray[np.float64]
    current_score: float
    current_support_distance: float
    epsilon: float
    lambda_motion: float
    estimator: str
    anchors: list[AnchorEvidence]
    n_candidates: int
    n_admissible: int
    rejected: dict[
        str, int
    ]  # first failing constraint per candidate: support, feasibility:<why>, negative_score, path:<why>
    violations: dict[str, int]  # every candidate counted under every constraint it violates
    path: NDArray[np.float64]  # (m, d) waypoints from s_t to s*
    build_ms: float
    fit_ms: float
    needed: bool = True  # False: s_t is already accepted by the next policy's region; s* = s_t, no motion

    def summary(self) -> dict[str, Any]:
        return {"target_score": self.target_score, "support_distance": self.support_distance,
                "motion_cost": self.motion_cost, "n_candidates": self.n_candidates,
                "n_admissible": self.n_admissible, "rejected": dict(self.rejected), "needed": self.needed}


def _stay(dist: SpatialDistribution, s_t: NDArray[np.float64], config: BridgeConfig,
          feasibility: FeasibilityCheck) -> tuple[bool, float, float]:
    """Whether s_t itself is an acceptable start (the 'no bridge needed' rule), its support distance
    and score. rank_svm: in R_conf, feasible and f_score ≥ 0; nearest: in R_conf and feasible."""
    support = float(dist.support_distance(s_t)[0])
    score = float(dist.score(s_t)[0])
    ok = support <= dist.epsilon and feasibility(s_t[None])[0] == ""
    if config.estimator != "nearest":
        ok = ok and score >= 0
    return ok, support, score


def select_target(dist: SpatialDistribution, s_t: NDArray[np.float64], config: BridgeConfig,
                  feasibility: FeasibilityCheck | None = None, motion_cost: MotionCost | None = None,
                  candidates: NDArray[np.float64] | None = None, t_start: float | None = None) -> BridgePlan:
    """Stages 2–3: score candidates, apply R_conf ∩ S_plan and f ≥ 0, take the best objective."""
    t_start = time.perf_counter() if t_start is None else t_start
    feasibility = feasibility or PandaFeasibility()
    motion_cost = motion_cost or JointSpaceCost()
    s_t = np.asarray(s_t, dtype=float).reshape(-1)
    if s_t.shape[0] != dist.states.shape[1]:
        raise InvalidInput(f"current state has dimension {s_t.shape[0]}, memory states {dist.states.shape[1]}",
                           field="state")
    s_t = dist.canonical(s_t)[0]
    stay, cur_support, cur_score = _stay(dist, s_t, config, feasibility)
    evidence = [AnchorEvidence(a.node_id, a.trajectory_id, float(a.similarity), a.policy,
                               int((dist.groups == i).sum())) for i, a in enumerate(dist.anchors)]
    if stay:
        return BridgePlan(
            target_state=s_t.copy(), target_score=cur_score, support_distance=cur_support, motion_cost=0.0,
            objective=cur_score, current_state=s_t, current_score=cur_score, current_support_distance=cur_support,
            epsilon=dist.epsilon, lambda_motion=config.lambda_motion, estimator=config.estimator, anchors=evidence,
            n_candidates=0, n_admissible=0, rejected={}, violations={}, path=np.stack([s_t, s_t]),
            build_ms=(time.perf_counter() - t_start) * 1e3, fit_ms=dist.fit_ms, needed=False)
    candidates_are_sampled = candidates is None
    if candidates is None:
        rng = np.random.default_rng(config.seed)
        candidates = sample_candidates(dist, config.n_candidates, config.sample_scale, rng)
    cands = dist.canonical(candidates)
    support = dist.support_distance(cands)
    score = dist.score(cands)
    feas = feasibility(cands)
    in_support = support <= dist.epsilon
    open_hand = ~hand_closed(cands)
    feasible = feas == ""
    nonneg = score >= 0

    violations: Counter[str] = Counter()
    violations["support"] = int((~in_support).sum())
    violations["hand_closed"] = int((~open_hand).sum())
    for reason, count in Counter(r for r in feas if r).items():
        violations[f"feasibility:{reason}"] = count
    violations["negative_score"] = int((~nonneg).sum())
    rejected: Counter[str] = Counter()
    rejected["support"] = int((~in_support).sum())
    rejected["hand_closed"] = int((in_support & ~open_hand).sum())
    for reason, count in Counter(feas[in_support & open_hand & ~feasible]).items():
        rejected[f"feasibility:{reason}"] = count
    rejected["negative_score"] = int((in_support & open_hand & feasible & ~nonneg).sum())

    admissible = in_support & open_hand & feasible & nonneg
    cost = motion_cost(s_t, cands)
    # Baseline without a progress model: the feasible open-hand *memory state* nearest to s_t (L2).
    is_memory = np.zeros(len(cands), bool)
    if candidates_are_sampled:
        is_memory[: len(dist.states)] = True
    else:
        is_memory = dist.support_distance(cands) <= 1e-9
    nearest = (is_memory & open_hand & feasible, -np.linalg.norm(cands - s_t, axis=1))
    estimator = config.estimator
    if config.estimator == "nearest":
        admissible, objective = nearest
    else:
        objective = score - config.lambda_motion * cost
    chosen, order = _first_clear_path(s_t, cands, admissible, objective, feasibility, config, rejected)
    if chosen < 0 and config.estimator != "nearest":
        # The ranking model found no target (every open-hand state scored behind anchors where the next
        # policy already held its object): the nearest open-hand memory state instead, which the handoff
        # benchmark measures at least as good on every pair it covers.
        fallback, _ = _first_clear_path(s_t, cands, nearest[0], nearest[1], feasibility, config, Counter())
        if fallback >= 0:
            chosen, objective, admissible = fallback, nearest[1], nearest[0]
            estimator = f"nearest (fallback: {config.estimator} found no admissible target)"
    counts = {k: v for k, v in rejected.items() if v}
    if chosen < 0:
        raise NoAdmissibleTarget(_no_target_reason(len(cands), counts, order.size),
                                 details={"n_candidates": len(cands), "rejected": counts,
                                          "violations": {k: v for k, v in violations.items() if v}})
    target = cands[chosen]
    path = np.linspace(s_t, target, config.path_checks + 1)
    return BridgePlan(
        target_state=target, target_score=float(score[chosen]), support_distance=float(support[chosen]),
        motion_cost=float(cost[chosen]), objective=float(objective[chosen]), current_state=s_t,
        current_score=cur_score, current_support_distance=cur_support,
        epsilon=dist.epsilon, lambda_motion=config.lambda_motion, estimator=estimator,
        anchors=evidence, n_candidates=len(cands), n_admissible=int(admissible.sum()), rejected=counts,
        violations={k: v for k, v in violations.items() if v}, path=path,
        build_ms=(time.perf_counter() - t_start) * 1e3, fit_ms=dist.fit_ms,
    )


def _first_clear_path(
    s_t: NDArray[np.float64],
    cands: NDArray[np.float64],
    admissible: NDArray[np.bool_],
    objective: NDArray[np.float64],
    feasibility: FeasibilityCheck,
    config: BridgeConfig,
    rejected: Counter[str],
) -> tuple[int, NDArray[np.intp]]:
    """The best admissible candidate (by objective) whose straight path from s_t is clear, or -1."""
    order = np.flatnonzero(admissible)
    order = order[np.argsort(-objective[order], kind="stable")]
    for idx in order:
        why = path_rejection(s_t, cands[idx], feasibility, config.path_checks)
        if not why:
            return int(idx), order
        rejected[why] += 1
    return -1, order


def _no_target_reason(n: int, rejected: dict[str, int], n_admissible: int) -> str:
    if n == 0:
        return "no candidate states were generated (n_candidates = 0 and empty memory window)"
    if rejected.get("support", 0) == n:
        return (f"all {n} candidates lie outside the support region R_conf (farther than ε from every "
                "retrieved memory state); increase bridge.epsilon or retrieve more anchors")
    parts = ", ".join(f"{k}: {v}" for k, v in sorted(rejected.items(), key=lambda kv: -kv[1]))
    if n_admissible:
        return (f"the {n_admissible} admissible targets all failed the path check from the current state ({parts})")
    main = max(rejected, key=lambda k: rejected[k])
    hint = {"negative_score": "every supported, reachable candidate scores behind the anchors",
            "hand_closed": "the supported memory states have the hand shut (the next policy was holding its "
                           "object there), which a bridge cannot reproduce",
            }.get(main, f"most candidates fail {main}")
    return f"no admissible handoff target among {n} candidates — {hint} ({parts})"


def build_bridge(anchors: Iterable[AnchorWindow] | Callable[[], Iterable[AnchorWindow]],
                 s_t: NDArray[np.float64], config: BridgeConfig | None = None, *,
                 feasibility: FeasibilityCheck | None = None, motion_cost: MotionCost | None = None,
                 estimator: ProgressEstimator | None = None) -> BridgePlan:
    """All three stages: anchors + current state -> :class:`BridgePlan` (or NoAdmissibleTarget)."""
    t0 = time.perf_counter()
    config = config or BridgeConfig()
    dist = build_distribution(anchors, config, estimator)
    return select_target(dist, s_t, config, feasibility, motion_cost, t_start=t0)


