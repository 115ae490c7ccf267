"""The Memory Bridge's region of the next policy (paper §3.2.2, stages 1–2): distribution and scoring.

Given the anchors N_t = Retrieve_{M_{k+1}}(g_{t+1}, o_t) from the *next* policy's memory bank, each
with its linked trajectory:

1. **Spatial distribution construction** — expand anchor i over offsets j ∈ {−l … l} along its
   trajectory (clipped at the trajectory's ends), giving pairs (s_{i,j}, y_{i,j} = j·Δt);
   fit f_score on them (pairwise-ranking SVM by default); S_ret = {s_{i,j}};
   R_conf = {s : min_{s̄ ∈ S_ret} ‖s − s̄‖₂ ≤ ε} (a KD-tree answers the min).
2. **Spatial state scoring** — f_score(s) is meaningful only inside R_conf; its sign is progress
   relative to the anchors. :func:`score_state` is the compatibility check's view of one state.

Stage 3 (candidates, constraints, the chosen target) is ``bridge.targets``. Everything here is
numpy over plain arrays; failures raise :class:`core.errors.NoAdmissibleTarget` naming the stage.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from bridge.estimators import ProgressEstimator, make_estimator
from bridge.kinematics import PandaKinematics
from core.errors import InvalidInput, NoAdmissibleTarget
from sim.types import ROBOT_STATE_LAYOUT

_R = slice(*ROBOT_STATE_LAYOUT["eef_quat"])
ROBOT_STATE_DIM = max(stop for _, stop in ROBOT_STATE_LAYOUT.values())


def canonical_quaternions(states: NDArray[np.float64], ref: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """Flip each end-effector quaternion into the hemisphere of ``ref``: q and −q are the same
    orientation, and an L2 distance (or a linear model) must not see a sign flip as a large move.
    Panda top-down grasps sit near w ≈ 0, exactly where raw quaternion signs flip."""
    s = np.array(np.atleast_2d(states), dtype=float)
    if ref is None or s.shape[1] < _R.stop:
        return s
    flip = s[:, _R] @ ref < 0
    s[flip, _R] = -s[flip, _R]
    return s


@dataclass(frozen=True)
class AnchorWindow:
    """A retrieved anchor node n_{i,0} and (part of) its linked trajectory, in temporal order.

    ``states[anchor_index]`` is s(n_{i,0}); the window may be longer than ±l (it is clipped).
    """

    node_id: str
    trajectory_id: str
    states: NDArray[np.float64]  # (m, d_s)
    anchor_index: int
    similarity: float = 0.0  # the retrieval score, kept as evidence
    policy: str = ""

    def __post_init__(self) -> None:
        s = np.asarray(self.states, dtype=float)
        if s.ndim != 2 or len(s) == 0:
            raise InvalidInput(f"anchor {self.node_id}: states must be a non-empty (m, d) array", field="anchors")
        if not 0 <= self.anchor_index < len(s):
            raise InvalidInput(f"anchor {self.node_id}: anchor_index {self.anchor_index} outside 0..{len(s) - 1}",
                               field="anchors")
        object.__setattr__(self, "states", s)


@dataclass(frozen=True)
class BridgeConfig:
    """The bridge's parameters; :meth:`from_params` reads them from the tunable parameter store."""

    l: int = 6  # noqa: E741 -- the paper's name
    dt: float = 0.05
    epsilon: float = 0.15
    lambda_motion: float = 0.5
    n_candidates: int = 512
    sample_scale: float = 0.5
    estimator: str = "rank_svm"
    svm_c: float = 1.0
    accept_support: float = 1.0
    seed: int = 0
    path_checks: int = 12  # interpolated states checked on the path s_t -> s*
    kinematic_candidates: bool = True  # sample in joint space, pose by calibrated FK (bridge_kinematics)

    def __post_init__(self) -> None:
        for name, ok in (("l", self.l >= 0), ("dt", self.dt > 0), ("epsilon", self.epsilon > 0),
                         ("lambda_motion", self.lambda_motion >= 0), ("n_candidates", self.n_candidates >= 0),
                         ("sample_scale", self.sample_scale >= 0)):
            if not ok:
                raise InvalidInput(f"bridge parameter {name} out of range: {getattr(self, name)!r}", field=name)

    @staticmethod
    def from_params(params: Any, **overrides: Any) -> BridgeConfig:
        """Read K-independent bridge parameters from a ``core.params.ParamStore``."""
        values: dict[str, Any] = dict(
            l=int(params.get("bridge.l")), dt=float(params.get("bridge.dt")),
            epsilon=float(params.get("bridge.epsilon")), lambda_motion=float(params.get("bridge.lambda_motion")),
            n_candidates=int(params.get("bridge.n_candidates")), sample_scale=float(params.get("bridge.sample_scale")),
            estimator=str(params.get("bridge.estimator")), svm_c=float(params.get("bridge.svm_c")),
            accept_support=float(params.get("bridge.accept_support")),
        )
        values.update({k: v for k, v in overrides.items() if v is not None})
        return BridgeConfig(**values)


@dataclass
class SpatialDistribution:
    """S_ret with its scores, the fitted f_score and the support region R_conf (radius ε)."""

    states: NDArray[np.float64]  # (n, d) S_ret
    scores: NDArray[np.float64]  # (n,) y_{i,j} = j·Δt
    groups: NDArray[np.int64]  # (n,) anchor index i
    is_anchor: NDArray[np.bool_]  # (n,), j == 0
    estimator: ProgressEstimator
    epsilon: float
    anchors: list[AnchorWindow]
    fit_ms: float = 0.0
    quat_ref: NDArray[np.float64] | None = None  # the hemisphere all quaternions are flipped into
    # joints -> grip-site pose, calibrated on S_ret; None where the states are not a Panda's (synthetic
    # banks) or the fit is poor: candidates are then perturbed component-wise
    kinematics: Any = None
    _tree: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        from scipy.spatial import cKDTree

        self._tree = cKDTree(self.states)

    def canonical(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        return canonical_quaternions(np.asarray(states, dtype=float), self.quat_ref)

    def support_distance(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        """d(s, S_ret) = min ‖s − s̄‖₂ over the expanded memory states."""
        d, _ = self._tree.query(self.canonical(states), k=1)
        return np.asarray(d, dtype=float).reshape(-1)

    def nearest(self, states: NDArray[np.float64]) -> NDArray[np.intp]:
        _, i = self._tree.query(self.canonical(states), k=1)
        return np.asarray(i).reshape(-1)

    def in_support(self, states: NDArray[np.float64]) -> NDArray[np.bool_]:
        return self.support_distance(states) <= self.epsilon

    def score(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        """f_score(s): relative progress; only meaningful where :meth:`in_support` holds."""
        return np.asarray(self.estimator.score(self.canonical(states)), dtype=float)


def expand_anchors(
    anchors: Iterable[AnchorWindow],
    l: int,  # noqa: E741
    dt: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], NDArray[np.bool_], list[AnchorWindow]]:
    """The state–score pairs (s_{i,j}, j·Δt) for j ∈ {−l … l}, clipped at each trajectory's ends."""
    states: list[NDArray[np.float64]] = []
    scores: list[NDArray[np.float64]] = []
    groups: list[NDArray[np.int64]] = []
    used: list[AnchorWindow] = []
    dim = None
    for i, a in enumerate(anchors):
        if dim is None:
            dim = a.states.shape[1]
        elif a.states.shape[1] != dim:
            raise InvalidInput(f"anchor {a.node_id} has states of dimension {a.states.shape[1]}, others {dim}",
                               field="anchors")
        lo, hi = max(0, a.anchor_index - l), min(len(a.states), a.anchor_index + l + 1)
        j = np.arange(lo, hi) - a.anchor_index
        states.append(a.states[lo:hi])
        scores.append(j * dt)
        groups.append(np.full(hi - lo, i, dtype=np.int64))
        used.append(a)
    if not used:
        raise NoAdmissibleTarget("no anchor nodes: the next policy's memory bank returned nothing for this "
                                 "subtask and observation, so there is no in-distribution region to bridge to",
                                 details={"stage": "anchors"})
    s, y, g = np.concatenate(states), np.concatenate(scores).astype(float), np.concatenate(groups)
    return s, y, g, y == 0, used


def quaternion_reference(states: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The first state's quaternion, the hemisphere the whole distribution is expressed in."""
    if states.shape[1] < _R.stop:
        return None
    q = states[0, _R]
    return q / max(float(np.linalg.norm(q)), 1e-12)


def build_distribution(anchors: Iterable[AnchorWindow] | Callable[[], Iterable[AnchorWindow]],
                       config: BridgeConfig, estimator: ProgressEstimator | None = None) -> SpatialDistribution:
    """Stage 1: expand the anchors, fit f_score, index S_ret for the support test."""
    source = anchors() if callable(anchors) else anchors
    s, y, g, is_anchor, used = expand_anchors(source, config.l, config.dt)
    ref = quaternion_reference(s)
    s = canonical_quaternions(s, ref)
    t0 = time.perf_counter()
    est = estimator or make_estimator(config.estimator, c=config.svm_c, seed=config.seed)
    est.fit(s, y, g)
    fit_ms = (time.perf_counter() - t0) * 1e3
    kin = None
    if config.kinematic_candidates and s.shape[1] == ROBOT_STATE_DIM and len(s) >= 8:

        fitted = PandaKinematics.fit(s)
        kin = fitted if fitted.ok else None
    return SpatialDistribution(s, y, g, is_anchor, est, config.epsilon, used, fit_ms, ref, kin)


SupportVerdict = Literal["in_distribution", "out_of_distribution"]


@dataclass(frozen=True)
class Compatibility:
    """How well a robot state fits a policy's in-distribution region (the compatibility check)."""

    support_distance: float
    epsilon: float
    threshold: float  # accept_support · ε
    progress_score: float
    normalised: float  # exp(−d/ε) ∈ (0, 1]: 1 on a memory state, 0.37 at the support boundary
    in_support: bool
    verdict: SupportVerdict  # in_distribution: within accept_support · ε of a memory state
    nearest_state: NDArray[np.float64]
    n_memory_states: int

    def to_dict(self) -> dict[str, Any]:
        return {"support_distance": self.support_distance, "epsilon": self.epsilon, "threshold": self.threshold,
                "progress_score": self.progress_score, "normalised": self.normalised,
                "in_support": self.in_support, "verdict": self.verdict, "n_memory_states": self.n_memory_states}


def score_state(dist: SpatialDistribution, s: NDArray[np.float64], accept_support: float = 1.0) -> Compatibility:
    """Support distance, progress score and a verdict for one robot state against a distribution."""
    s = np.asarray(s, dtype=float).reshape(1, -1)
    d = float(dist.support_distance(s)[0])
    threshold = accept_support * dist.epsilon
    nearest = dist.states[int(dist.nearest(s)[0])]
    return Compatibility(
        support_distance=d, epsilon=dist.epsilon, threshold=threshold, progress_score=float(dist.score(s)[0]),
        normalised=float(np.exp(-d / dist.epsilon)), in_support=d <= dist.epsilon,
        verdict="in_distribution" if d <= threshold else "out_of_distribution",
        nearest_state=nearest, n_memory_states=len(dist.states),
    )
