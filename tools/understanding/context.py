"""Visual and semantic context: how close the current situation is to what each policy knows.

Both are cosine similarities between a query embedding and a policy's reference embeddings:

- visual — the current camera frame against the visual embeddings of the nodes of the policy's
  training / rollout trajectories in memory;
- semantic — the instruction (or candidate subtasks) against the policy card's language: its
  summary, skills and training-task descriptions.

Per policy the similarity is the mean of the top-k cosines (k small: robust to one lucky match,
still a nearest-neighbour statistic), with the best matches kept as evidence.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from core.errors import InvalidInput


@dataclass(frozen=True)
class PolicySimilarity:
    policy: str
    similarity: float  # mean of the top-k cosines
    best: float
    n_reference: int
    nearest: list[tuple[str, float]]  # (reference id or text, cosine), best first


def _unit(x: np.ndarray) -> np.ndarray:
    x = np.atleast_2d(np.asarray(x, dtype=np.float64))
    return x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)


def similarity_by_policy(query: np.ndarray, references: Mapping[str, tuple[np.ndarray, Sequence[str]]],
                         top_k: int = 5, n_evidence: int = 3) -> list[PolicySimilarity]:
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


def card_texts(card: object) -> list[str]:
    """The language a policy card associates with its policy: summary, skills, training tasks."""
    texts = [str(getattr(card, "summary", ""))]
    caps = getattr(card, "capabilities", None)
    if caps is not None:
        texts += [f"{s.replace('_', ' ')}" for s in getattr(caps, "skills", [])]
    texts += [str(t) for t in getattr(card, "training_tasks", [])]
    return [t for t in texts if t.strip()]
