"""Retrieve_M(g, o): hierarchical text -> visual top-K retrieval (paper §3.2.1).

1. Text stage: cosine of e_text(g) with the embeddings of the *unique* stored instructions (faiss
   inner product on unit vectors). Every node of one instruction shares that instruction's score,
   so the K_text best nodes are the nodes of the best instructions, taken in score order until at
   least K_text nodes pass the filters (policy bank, successful trajectories). Nodes tied with the
   last one taken are all kept, so the set never depends on arbitrary tie-breaking.
2. Visual stage: cosine of e_vis(o) with those candidates' visual embeddings (numpy over the node
   cache); the K_vis best are returned, with both scores. Without an observation, or for nodes
   without an image, the order falls back to the text score.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from core.errors import InvalidInput
from memory_store.encoders import normalize_rows

if TYPE_CHECKING:
    from memory_store.db import MemoryStore


@dataclass(frozen=True)
class RetrievedNode:
    node_id: int
    trajectory_id: int
    instruction: str
    policy: str
    success: bool
    text_score: float
    visual_score: float | None
    rank: int

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def retrieve(store: MemoryStore, instruction: str, image: np.ndarray | None = None, *, k_text: int = 256,
             k_vis: int = 10, policy: str | None = None, success_only: bool = False,
             text_embedding: np.ndarray | None = None, visual_embedding: np.ndarray | None = None,
             include_bridges: bool = True, min_text_score: float | None = None,
             sync: bool = True) -> list[RetrievedNode]:
    """Top-K_vis nodes among the top-K_text by instruction similarity; see the module docstring.

    ``policy`` restricts to that policy's bank M_i, ``success_only`` to successful trajectories,
    ``include_bridges=False`` leaves out Memory Bridge handoff trajectories, ``min_text_score``
    drops instructions less similar than that to the query (off by default, as in the paper)."""
    if k_text < 1 or k_vis < 1:
        raise InvalidInput("k_text and k_vis must be >= 1", field="k_text")
    if sync:
        store.sync_indices()
    q_text = (normalize_rows(np.asarray(text_embedding).reshape(1, -1))[0] if text_embedding is not None
              else store.text_encoder.encode([instruction])[0])
    q_vis = None
    if visual_embedding is not None:
        q_vis = normalize_rows(np.asarray(visual_embedding).reshape(1, -1))[0]
    elif image is not None:
        q_vis = store.visual_encoder.encode([image])[0]
    if q_text.shape != (store.text_encoder.dim,):
        raise InvalidInput(f"text embedding must have {store.text_encoder.dim} values", field="text_embedding")
    if q_vis is not None and q_vis.shape != (store.visual_encoder.dim,):
        raise InvalidInput(f"visual embedding must have {store.visual_encoder.dim} values", field="visual_embedding")
    rows, ranks, scores, iids = _text_stage(store, q_text, k_text, policy, success_only, include_bridges)
    if min_text_score is not None and len(rows):
        keep = scores[ranks] >= min_text_score
        rows, ranks = rows[keep], ranks[keep]
    if len(rows) == 0:
        return []
    cache = store.node_cache
    text_scores = scores[ranks]
    if q_vis is not None:
        # einsum, not BLAS: for a few hundred rows, waking BLAS threads costs more than the product.
        vis = np.where(cache.has_vis[rows], np.einsum("ij,j->i", cache.vis[rows], q_vis), -np.inf)
        order = np.lexsort((-text_scores, -vis))  # visual first, text breaks ties
    else:
        vis = None
        order = np.argsort(-text_scores, kind="stable")
    top = order[:k_vis]
    node_rows = rows[top]
    texts = _instruction_texts(store, [int(iids[r]) for r in ranks[top]])
    policy_names = {v: k for k, v in cache.policies.items()}
    out = []
    node_id, traj_id, pol, succ = cache.node_id, cache.trajectory_id, cache.policy, cache.success
    for rank, (j, r) in enumerate(zip(top.tolist(), node_rows.tolist(), strict=True)):
        v = None if vis is None or not np.isfinite(vis[j]) else float(vis[j])
        out.append(RetrievedNode(int(node_id[r]), int(traj_id[r]), texts[int(iids[ranks[j]])],
                                 policy_names[int(pol[r])], bool(succ[r]), float(text_scores[j]), v, rank))
    return out


def _text_stage(store: MemoryStore, q_text: np.ndarray, k_text: int, policy: str | None,
                success_only: bool, include_bridges: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Widen the instruction search until K_text filtered nodes are found or instructions run out."""
    n_instr = len(store.text_index)
    k = min(max(16, k_text // 64), n_instr)
    while True:
        scores, iids = store.text_index.search(q_text, k)
        rows, ranks = store.node_cache.candidates(iids, policy, success_only, k_text, include_bridges)
        if len(rows) >= k_text or k >= n_instr:
            return rows, ranks, scores, iids
        k = min(k * 4, n_instr)


def _instruction_texts(store: MemoryStore, ids: list[int]) -> dict[int, str]:
    uniq = sorted(set(ids))
    with store._lock:
        rows = store._conn.execute(f"SELECT id, text FROM instructions WHERE id IN ({','.join('?' * len(uniq))})",
                                   uniq).fetchall()
    return {int(r[0]): r[1] for r in rows}


def exact_retrieve(text_emb: np.ndarray, node_instr: np.ndarray, vis: np.ndarray, q_text: np.ndarray,
                   q_vis: np.ndarray, k_text: int, k_vis: int) -> np.ndarray:
    """Reference: exhaustive hierarchical search over every node (for recall measurements).
    ``text_emb[node_instr]`` is each node's text embedding; ties at the K_text-th score are kept."""
    node_scores = (text_emb @ q_text)[node_instr]
    kth = np.partition(node_scores, -k_text)[-k_text] if len(node_scores) > k_text else node_scores.min()
    cand = np.nonzero(node_scores >= kth)[0]
    vs = vis[cand] @ q_vis
    order = np.lexsort((-node_scores[cand], -vs))
    return cand[order[:k_vis]]
