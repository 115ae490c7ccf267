"""What the understanding checks compare the current camera frame with, taken from memory.

- Input quality: the *same camera in the same scene under nominal conditions* — frames of memory
  trajectories whose context says this scene (suite and task) and no perturbation. A lighting
  change is only visible relative to what this camera normally sees (``quality`` module).
- Visual context: per policy, the layout descriptor of every node image of that policy's
  trajectories, next to the CNN embeddings the memory already stores (``context`` module).

Both are cached per store generation and node count, so repeated checks decode each stored PNG
once. Memory stores agentview frames (``policies.recording.IMAGE_CAMERA``) at its own size; the
checks render the current frame at that size so that like is compared with like.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import UnknownPolicy
from memory_store.encoders_layout import LayoutEncoder
from tools.understanding import quality as qa
from tools.understanding.context import visual_vectors

MEMORY_CAMERA = "agentview"  # the camera whose frames memory nodes carry (policies.recording.IMAGE_CAMERA)
MAX_TRAJECTORIES = 500  # newest trajectories scanned for a scene's nominal frames
_lock = threading.Lock()
_photometric: dict[tuple[Any, ...], PhotometricMatch | None] = {}
_layout: dict[tuple[Any, ...], tuple[NDArray[np.float32], int]] = {}  # node -> (descriptor, image side)
LAYOUT = LayoutEncoder()


@dataclass(frozen=True)
class PhotometricMatch:
    reference: qa.PhotometricReference
    size: int  # side of the reference frames: the current frame is rendered at this size
    trajectories: int


def _store_key(store: Any) -> tuple[Any, ...]:
    counts = store.counts()
    return (store.location, store.generation(), counts["trajectories"], counts["nodes"])


def nominal_scene_reference(store: Any, suite: str, task: str, max_frames: int) -> PhotometricMatch | None:
    """The photometric reference of ``suite/task``'s nominal frames in memory, or None if memory holds
    fewer than ``qa.MIN_REFERENCE_FRAMES`` of them. Frames are taken evenly over the trajectories
    (deterministic: trajectory and step order), at most ``max_frames``."""
    key = (*_store_key(store), suite, task, int(max_frames))
    with _lock:
        if key in _photometric:
            return _photometric[key]
    trajs = [t for t in store.list_trajectories(limit=MAX_TRAJECTORIES)
             if t.context.get("suite") == suite and t.context.get("scene") == task
             and t.context.get("perturbation", "none") == "none"]
    node_ids: list[int] = []
    for t in sorted(trajs, key=lambda t: t.id):
        node_ids += [n.id for n in store.get_trajectory(t.id)[1] if n.has_image]
    match = None
    if len(node_ids) >= qa.MIN_REFERENCE_FRAMES:
        pick = np.unique(np.linspace(0, len(node_ids) - 1, min(max_frames, len(node_ids))).round().astype(int))
        images = [img for img in (store.get_image(node_ids[i]) for i in pick) if img is not None]
        sizes = {img.shape[:2] for img in images}
        if len(images) >= qa.MIN_REFERENCE_FRAMES and len(sizes) == 1 and images[0].ndim == 3:
            h, w = images[0].shape[:2]
            if h == w:
                match = PhotometricMatch(qa.PhotometricReference.from_images(images), int(h), len(trajs))
    with _lock:
        _photometric[key] = match
    return match


def node_layouts(store: Any, node_ids: NDArray[np.int64]) -> tuple[NDArray[np.float32], int | None]:
    """Layout descriptors (N, LAYOUT.dim) of the given memory nodes' images, and the side of the
    first image (None if there are none). A node whose image is missing gets a zero row (no layout
    evidence: its layout cosine is 0)."""
    out = np.zeros((len(node_ids), LAYOUT.dim), dtype=np.float32)
    size: int | None = None
    gen = (store.location, store.generation())
    for i, nid in enumerate(node_ids):
        key = (*gen, int(nid))
        with _lock:
            cached = _layout.get(key)
        if cached is None:
            img = store.get_image(int(nid))
            if img is None:
                continue
            cached = (LAYOUT.describe(img), int(img.shape[0]))
            with _lock:
                _layout[key] = cached
        out[i] = cached[0]
        size = cached[1] if size is None else size
    return out, size


def clear_caches() -> None:
    """Forget cached references (tests; a server reloading memory)."""
    with _lock:
        _photometric.clear()
        _layout.clear()


# ---- visual context: each policy's nodes, shortlisted by the scene CNN, compared on layout too ----
# per policy: (scene-CNN embeddings (n, d), memory node ids (n,))
PolicyNodes = dict[str, tuple[NDArray[np.float32], NDArray[np.int64]]]


def policy_nodes(store: Any, policies: list[str]) -> PolicyNodes:
    """Per policy (all in memory if ``policies`` is empty): (CNN embeddings (n, d), node ids (n,))
    of its nodes that have a visual embedding. Unknown policies raise UnknownPolicy."""

    store.sync_indices()
    cache = store.node_cache
    known = dict(cache.policies)
    for p in policies:
        if p not in known:
            raise UnknownPolicy(p, known, field="policies", hint="no trajectories of it in memory")
    out = {}
    for name in policies or sorted(known):
        mask = (cache.policy == known[name]) & cache.has_vis
        out[name] = (cache.vis[mask], cache.node_id[mask].copy())
    return out


def memory_image_size(store: Any, nodes: PolicyNodes) -> int | None:
    """The side of the stored frames (from the first node with an image), None if there is none."""
    for _, ids in nodes.values():
        for nid in ids[:5]:
            _, side = node_layouts(store, np.asarray([nid]))
            if side is not None:
                return side
    return None


def shortlist(q_cnn: NDArray[np.floating[Any]], ref_cnn: NDArray[np.floating[Any]], m: int) -> NDArray[np.intp]:
    """Indices of the ``m`` references nearest to the query by scene-CNN cosine (all if fewer), in
    their original order. The CNN says *which scene and arm stage*; the layout comparison is then
    spent on those nodes only — like the memory's own text-then-visual retrieval — so a memory of
    thousands of frames costs ``m`` image decodes per policy, not thousands."""
    n = len(ref_cnn)
    if n <= m:
        return np.arange(n)
    cos = np.asarray(ref_cnn, dtype=np.float64) @ np.asarray(q_cnn, dtype=np.float64)
    return np.sort(np.argsort(-cos, kind="stable")[:m])


def combined_references(store: Any, nodes: PolicyNodes, q_cnn: NDArray[np.float64],
                        w_layout: float, candidates: int) -> dict[str, tuple[NDArray[np.floating[Any]], list[str]]]:
    """Per policy: (combined CNN + layout vectors of its shortlisted nodes, their node ids)."""

    out = {}
    for name, (cnn, ids) in nodes.items():
        keep = shortlist(q_cnn, cnn, candidates) if w_layout > 0 else np.arange(len(ids))
        layout = node_layouts(store, ids[keep])[0] if w_layout > 0 else np.zeros((len(keep), LAYOUT.dim))
        out[name] = (visual_vectors(cnn[keep], layout, w_layout), [str(int(i)) for i in ids[keep]])
    return out
