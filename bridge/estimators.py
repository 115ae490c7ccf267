"""Progress estimators f_score for the Memory Bridge (paper §3.2.2, App. B.2).

An estimator is fitted on the expanded state–score pairs (s_{i,j}, j·Δt), grouped by anchor i, and
predicts the local progress of any state. Scores are *relative to the anchors*: the anchors' mean
score is 0, a positive score means "further along the next policy's demonstrations than the
anchors", a negative one "behind them" — which is what the non-negative-score constraint reads.

- :class:`RankSVMEstimator` — the paper's choice: a pairwise-ranking linear SVM (RankSVM) on
  difference vectors of standardized states within each anchor's window, then calibrated to the
  time unit of the targets by a non-negative slope.
- :class:`KNNEstimator` — a non-parametric baseline: the mean score of the k nearest memory states.

Both standardize states with the mean and standard deviation of S_ret so that radians, metres and
gripper widths weigh comparably in the ranking model.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput, NotFound

_STD_FLOOR = 1e-3  # dimensions that do not vary in memory must not explode when standardized


@runtime_checkable
class ProgressEstimator(Protocol):
    name: str

    def fit(
        self, states: NDArray[np.float64], scores: NDArray[np.float64], groups: NDArray[np.int64]
    ) -> ProgressEstimator:
        """Fit on (n, d) states, their (n,) progress scores j·Δt and (n,) anchor-group ids."""

    def score(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        """(m, d) states -> (m,) progress scores, anchors at 0 on average."""


class _Standardizer:
    def __init__(self, states: NDArray[np.float64]):
        self.mean = states.mean(axis=0)
        self.std = np.maximum(states.std(axis=0), _STD_FLOOR)

    def __call__(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        z: NDArray[np.float64] = (states - self.mean) / self.std
        return z


def ranking_pairs(
    z: NDArray[np.float64], scores: NDArray[np.float64], groups: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Difference vectors z_a − z_b for every ordered pair within a group with score_a ≠ score_b.

    Label +1 when a is further along than b. Both orientations are emitted so the classes balance
    and the separating hyperplane passes through the origin (fit without an intercept).
    """
    diffs: list[NDArray[np.float64]] = []
    labels: list[NDArray[np.float64]] = []
    for g in np.unique(groups):
        idx = np.flatnonzero(groups == g)
        if idx.size < 2:
            continue
        a, b = np.triu_indices(idx.size, k=1)
        ia, ib = idx[a], idx[b]
        sign = np.sign(scores[ia] - scores[ib])
        keep = sign != 0
        d = (z[ia] - z[ib])[keep] * sign[keep, None]  # oriented so that +1 = "a ahead"
        diffs += [d, -d]
        labels += [np.ones(len(d)), -np.ones(len(d))]
    if not diffs:
        return np.zeros((0, z.shape[1])), np.zeros(0)
    return np.concatenate(diffs), np.concatenate(labels)


class RankSVMEstimator:
    """Pairwise-ranking linear SVM: f(s) = a·(w·z(s) − mean over anchors of w·z), a ≥ 0."""

    name = "rank_svm"

    def __init__(self, c: float = 1.0, max_pairs: int = 4000, seed: int = 0):
        self.c = float(c)
        self.max_pairs = max_pairs
        self.seed = seed
        self.w: NDArray[np.float64] | None = None
        self.offset = 0.0
        self.slope = 0.0
        self.n_pairs = 0

    def fit(
        self, states: NDArray[np.float64], scores: NDArray[np.float64], groups: NDArray[np.int64]
    ) -> RankSVMEstimator:
        from sklearn.svm import LinearSVC

        states = np.asarray(states, dtype=float)
        scores = np.asarray(scores, dtype=float)
        self._std = _Standardizer(states)
        z = self._std(states)
        x, y = ranking_pairs(z, scores, np.asarray(groups))
        if len(x) == 0:
            raise InvalidInput("the ranking estimator needs at least one anchor window with two nodes "
                               "at different offsets (is l = 0 or every trajectory a single node?)",
                               field="l")
        if len(x) > self.max_pairs:  # keep fitting time bounded on large windows
            pick = np.random.default_rng(self.seed).choice(len(x), self.max_pairs, replace=False)
            x, y = x[pick], y[pick]
        self.n_pairs = len(x)
        if not np.any(np.abs(x) > 1e-12):
            self.w = np.zeros(z.shape[1])  # the robot never moved in memory: no progress direction
        else:
            # Primal solver: many more pairs than state dimensions, and it is the fast one there.
            svm = LinearSVC(C=self.c, fit_intercept=False, dual=False, max_iter=5000, random_state=self.seed)
            svm.fit(x, y)
            self.w = svm.coef_.ravel().astype(float)
        raw = z @ self.w
        anchors = scores == 0
        self.offset = float(raw[anchors].mean()) if anchors.any() else float(raw.mean())
        centred = raw - self.offset
        denom = float(centred @ centred)
        # Least-squares slope through the anchors, clipped at 0: maps ranking units to seconds.
        self.slope = max(float(centred @ scores) / denom, 0.0) if denom > 1e-12 else 0.0
        return self

    def score(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.w is None:
            raise RuntimeError("RankSVMEstimator.score before fit")
        z = self._std(np.atleast_2d(np.asarray(states, dtype=float)))
        return self.slope * (z @ self.w - self.offset)


class KNNEstimator:
    """k-nearest-neighbour regression of the progress score in standardized state space."""

    name = "knn"

    def __init__(self, k: int = 3):
        self.k = k
        self._tree = None

    def fit(self, states: NDArray[np.float64], scores: NDArray[np.float64], groups: NDArray[np.int64]) -> KNNEstimator:
        from scipy.spatial import cKDTree

        states = np.asarray(states, dtype=float)
        self._std = _Standardizer(states)
        self._scores = np.asarray(scores, dtype=float)
        self._tree = cKDTree(self._std(states))
        return self

    def score(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._tree is None:
            raise RuntimeError("KNNEstimator.score before fit")
        k = min(self.k, len(self._scores))
        _, idx = self._tree.query(self._std(np.atleast_2d(np.asarray(states, dtype=float))), k=k)
        idx = np.asarray(idx).reshape(-1, k)
        return self._scores[idx].mean(axis=1)


def make_estimator(name: str, *, c: float = 1.0, seed: int = 0) -> ProgressEstimator:
    """The estimator for a ``bridge.estimator`` value. "nearest" uses no progress model: it is served
    by k-NN scores (so the support and sign tests still apply) and a nearest-anchor target rule."""
    if name == "rank_svm":
        return RankSVMEstimator(c=c, seed=seed)
    if name in ("knn", "nearest"):
        return KNNEstimator()

    raise NotFound(name, ["rank_svm", "knn", "nearest"], field="estimator")
