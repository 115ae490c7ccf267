"""`roboharness bench memory [--quick]`: retrieval latency and recall, insert throughput, footprint.

Synthetic but shaped like real memory: instructions are paraphrase clusters (unit 384-d vectors
around a few dozen task centres), hundreds of nodes per instruction, trajectories of 50-150 nodes
whose 128-d visual embeddings drift smoothly along the rollout around a per-scene centre, four
policies, ~70% successes. Queries perturb a stored node's instruction and visual embeddings.
Latency is Retrieve(g, o) with the embeddings given (encoding is measured separately: MiniLM is
cached per unique instruction string, the CNN runs once per observation). Recall@K compares with
exhaustive node-level hierarchical search (every node scored, ties at the K_text-th kept).
"""

from __future__ import annotations

import os
import resource
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from lab.report import BenchReport
from memory_store.db import MemoryStore
from memory_store.encoders import PrecomputedEncoder, normalize_rows
from memory_store.records import NodeRecord, TrajectoryRecord
from memory_store.retrieval import exact_retrieve

TEXT_DIM, VIS_DIM = 384, 128
POLICIES = ("tamp", "bc_pickplace", "bc_articulated", "pi0_remote")


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def build_bank(path: Path | str, n_nodes: int, rng: np.random.Generator,
               nodes_per_instruction: int = 300) -> dict[str, Any]:
    """A synthetic bank of ``n_nodes`` at ``path`` (a SQLite path or a PostgreSQL URL), its ground truth
    and the seconds its inserts took."""
    text_enc = PrecomputedEncoder("text", "bench-text", "1", TEXT_DIM)
    vis_enc = PrecomputedEncoder("visual", "bench-vis", "1", VIS_DIM)
    n_instr = max(4, n_nodes // nodes_per_instruction)
    centres = normalize_rows(rng.normal(size=(40, TEXT_DIM)))
    instr_emb = normalize_rows(centres[rng.integers(40, size=n_instr)] + 0.35 * rng.normal(size=(n_instr, TEXT_DIM)))
    scenes = normalize_rows(rng.normal(size=(20, VIS_DIM)))
    instr_scene = rng.integers(20, size=n_instr)
    store = MemoryStore(path, text_enc, vis_enc, image_mode="none")
    zero_state = np.zeros(16, dtype=np.float32)
    node_instr, vis_parts = [], []
    insert_s, inserted = 0.0, 0
    while inserted < n_nodes:
        i = int(rng.integers(n_instr))
        n = int(min(rng.integers(50, 151), n_nodes - inserted))
        drift = np.cumsum(0.08 * rng.normal(size=(n, VIS_DIM)), axis=0)
        vis = normalize_rows(scenes[instr_scene[i]] + 0.5 * rng.normal(size=VIS_DIM) + drift)
        name = f"instruction {i}"
        nodes = [NodeRecord(name, zero_state + k, None, 0.05 * k) for k in range(n)]
        rec = TrajectoryRecord(POLICIES[int(rng.integers(4))], name, "synthetic", nodes, bool(rng.random() < 0.7),
                               {"scene": f"scene{instr_scene[i]}"}, duration_s=0.05 * n)
        t0 = time.perf_counter()
        store.add_trajectory(rec, text_embeddings={name: instr_emb[i]}, visual_embeddings=vis)
        insert_s += time.perf_counter() - t0
        node_instr.append(np.full(n, i))
        vis_parts.append(vis)
        inserted += n
    return {"store": store, "instr_emb": instr_emb, "node_instr": np.concatenate(node_instr),
            "vis": np.concatenate(vis_parts), "insert_s": insert_s, "n_instr": n_instr}


def _measure(n_nodes: int, n_queries: int, rng: np.random.Generator, workdir: Path) -> dict[str, Any]:
    path = workdir / f"bench_{n_nodes}.sqlite"
    rss0 = _rss_mb()
    built = build_bank(path, n_nodes, rng)
    store: MemoryStore = built["store"]
    store.sync_indices()
    rss1 = _rss_mb()
    # Node ids are 1..N in insert order, so row j of node_instr / vis is node j + 1.
    instr_emb, node_instr, vis = built["instr_emb"], built["node_instr"], built["vis"]
    k_text, k_vis = 256, 10
    lat, lat_filtered, recalls = [], [], []
    for q in range(n_queries):
        j = int(rng.integers(len(node_instr)))
        q_text = normalize_rows(instr_emb[node_instr[j]] + 0.25 * rng.normal(size=TEXT_DIM) / np.sqrt(TEXT_DIM) * 4)
        q_vis = normalize_rows(vis[j] + 0.3 * rng.normal(size=VIS_DIM) / np.sqrt(VIS_DIM) * 4)
        t = time.perf_counter()
        hits = store.retrieve("", text_embedding=q_text, visual_embedding=q_vis, k_text=k_text, k_vis=k_vis)
        lat.append(time.perf_counter() - t)
        t = time.perf_counter()
        store.retrieve("", text_embedding=q_text, visual_embedding=q_vis, k_text=k_text, k_vis=k_vis,
                       policy=POLICIES[q % 4], success_only=True)
        lat_filtered.append(time.perf_counter() - t)
        if q < 100:
            want = set((exact_retrieve(instr_emb, node_instr, vis, q_text, q_vis, k_text, k_vis) + 1).tolist())
            recalls.append(len(want & {h.node_id for h in hits}) / k_vis)
    db_bytes = sum(os.path.getsize(p) for p in path.parent.glob(path.name + "*"))
    result = {
        "nodes": n_nodes,
        "instructions": built["n_instr"],
        "p50_ms": 1e3 * float(np.percentile(lat, 50)),
        "p95_ms": 1e3 * float(np.percentile(lat, 95)),
        "p50_ms_policy_success": 1e3 * float(np.percentile(lat_filtered, 50)),
        "p95_ms_policy_success": 1e3 * float(np.percentile(lat_filtered, 95)),
        "recall_at_10": float(np.mean(recalls)),
        "insert_nodes_per_s": n_nodes / built["insert_s"],
        "node_cache_mb": store.node_cache.nbytes() / 2**20,
        "rss_growth_mb": rss1 - rss0,
        "db_mb": db_bytes / 2**20,
    }
    store.close()
    for p in path.parent.glob(path.name + "*"):
        p.unlink()
    return result


def run(quick: bool = False) -> BenchReport:
    rng = np.random.default_rng(0)
    sizes = (10_000, 50_000) if quick else (10_000, 100_000, 1_000_000)
    workdir = Path(tempfile.mkdtemp(prefix="rh-membench-"))
    rows = []
    try:
        for n in sizes:
            rows.append(_measure(n, 100 if quick else 300, rng, workdir))
            print(rows[-1], flush=True)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    big = rows[-1]
    figures: dict[str, Any] = {f"n{r['nodes']}": r for r in rows}
    figures["max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    notes = [
        "targets at 1e6 nodes: p50 <= 5 ms, recall@10 >= 0.95, <= 4 GB"
        + ("" if quick else f"; measured p50 {big['p50_ms']:.2f} ms, recall@10 {big['recall_at_10']:.3f}, "
           f"cache {big['node_cache_mb']:.0f} MB + DB {big['db_mb']:.0f} MB on disk"),
        "latency excludes encoding the query (MiniLM ~3-12 ms per new sentence, cached per string)",
        "K_text = 256, K_vis = 10; the text stage is exact (flat inner product over unique instructions) "
        "below 50k instructions, so recall measures the instruction-deduplicated search against node-level "
        "exhaustive search",
    ]
    return BenchReport("memory", figures, rows, notes)
