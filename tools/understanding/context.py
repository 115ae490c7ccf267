"""Visual and semantic context: how close the current situation is to what each policy knows.

Both are cosine similarities between a query embedding and a policy's reference embeddings:

- visual — the current camera frame against the visual embeddings of the nodes of the policy's
  training / rollout trajectories in memory;
- semantic — the instruction (or candidate subtasks) against the policy card's language: its
  summary, skills and training-task descriptions.

Per policy the similarity is the mean of the top-k cosines (k small: robust to one lucky match,
still a nearest-neighbour statistic), with the best matches kept as evidence.

Visual similarity has two parts, because one embedding cannot serve both purposes: the memory's
scene CNN (what the scene is: trained to ignore lighting and small camera jitter, so blind to a
moved camera) and a layout descriptor (where the edges are: ``memory_store.encoders_layout``,
sensitive to viewpoint and background, robust to a global brightness change). Per reference node
the similarity is ``(1 − w_layout)·cos_cnn + w_layout·cos_layout`` — realised as one inner product
of concatenated, weighted unit vectors (:func:`visual_vectors`), so the top-k statistic is unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from memory_store.encoders import combine_embeddings


@dataclass(frozen=True)
class PolicySimilarity:
    policy: str
    similarity: float  # mean of the top-k cosines
    best: float
    n_reference: int
    nearest: list[tuple[str, float]]  # (reference id or text, cosine), best first


def _unit(x: NDArray[np.float64]) -> NDArray[np.float64]:
    x = np.atleast_2d(np.asarray(x, dtype=np.float64))
    unit: NDArray[np.float64] = x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)
    return unit


def similarity_by_policy(
    query: NDArray[np.float64],
    references: Mapping[str, tuple[NDArray[np.float64], Sequence[str]]],
    top_k: int = 5,
    n_evidence: int = 3,
) -> list[PolicySimilarity]:
    """``references``: policy -> ((n, d) embeddings, n labels). Several query rows (e.g. the
    instruction and its subtasks) count by their best match per reference. Sorted best first."""
    q = _unit(query)
    if not references:
        raise InvalidInput("no policies to compare against", field="policies")
    out = []
    for policy, (emb, labels) in references.items():
        emb = np.asarray(emb)
        if emb.size == 0:
            out.append(PolicySimilarity(policy, 0.0, 0.0, 0, []))
            continue
        if emb.shape[1] != q.shape[1]:
            raise InvalidInput(f"policy {policy}: reference dimension {emb.shape[1]} != query {q.shape[1]}",
                               field="embedding")
        cos = (q @ _unit(emb).T).max(axis=0)  # best query row per reference
        k = min(top_k, len(cos))
        top = np.argsort(-cos, kind="stable")[:max(k, n_evidence)]
        out.append(PolicySimilarity(policy, float(cos[top[:k]].mean()), float(cos[top[0]]), len(cos),
                                    [(str(labels[i]), float(cos[i])) for i in top[:n_evidence]]))
    return sorted(out, key=lambda s: -s.similarity)


def visual_vectors(
    cnn: NDArray[np.floating[Any]], layout: NDArray[np.floating[Any]], w_layout: float
) -> NDArray[np.floating[Any]]:
    """Per row, one unit vector whose inner products are (1 − w)·cos_cnn + w·cos_layout."""

    if not 0.0 <= w_layout <= 1.0:
        raise InvalidInput(f"w_layout must be in [0, 1], got {w_layout}", field="w_layout")
    cnn, layout = np.atleast_2d(cnn), np.atleast_2d(layout)
    if len(cnn) != len(layout):
        raise InvalidInput(f"{len(cnn)} CNN rows but {len(layout)} layout rows", field="embedding")
    if len(cnn) == 0:
        return np.zeros((0, cnn.shape[1] + layout.shape[1]), dtype=np.float32)
    return combine_embeddings([cnn, layout], [1.0 - w_layout, w_layout])


def card_texts(card: object) -> list[str]:
    """The language a policy card associates with its policy: summary, skills, training tasks."""
    texts = [str(getattr(card, "summary", ""))]
    caps = getattr(card, "capabilities", None)
    if caps is not None:
        texts += [f"{s.replace('_', ' ')}" for s in getattr(caps, "skills", [])]
    texts += [str(t) for t in getattr(card, "training_tasks", [])]
    return [t for t in texts if t.strip()]
