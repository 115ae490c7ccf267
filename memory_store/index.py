"""Search structures kept beside the database and brought back in line with it.

- :class:`InstructionIndex`: faiss inner product over the unit text embeddings of *unique*
  instructions (thousands of rows, not millions of nodes), ids = ``instructions.id``. Persisted as
  ``<db>.text.faiss`` plus a JSON sidecar holding a high-water mark (largest id indexed), the row
  count and the encoder identity. Instructions are append-only, so on open the index is verified
  against the database and caught up (ids above the mark) or rebuilt (anything inconsistent). It is
  saved only after the database commits (at most every few seconds, and on close), so after a crash
  it can lag the database, never lead it.
- :class:`NodeCache`: the visual stage's arrays (node id, instruction id, policy, success, visual
  embedding) grouped by instruction, loaded from the database and extended by node-id high-water
  mark before each search, so writes from other processes are seen.

Above ``HNSW_THRESHOLD`` instructions the text index switches from exact flat search to HNSW.
"""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import StoreError

HNSW_THRESHOLD = 50_000
SAVE_EVERY_S = 5.0


_faiss_ready = False


def preload() -> None:
    """Import the index library now (about 0.2 s), so the first store opened in this process does not."""
    _faiss()


def _faiss() -> Any:
    global _faiss_ready
    import faiss

    if not _faiss_ready:
        # One query searches a few thousand rows: OpenMP fan-out costs far more than it saves
        # (38 ms vs 0.05 ms per query measured on a busy 2-core machine).
        faiss.omp_set_num_threads(1)
        _faiss_ready = True
    return faiss


class InstructionIndex:
    def __init__(self, db_path: Path | None, dim: int, encoder_identity: str) -> None:
        self.dim = dim
        self.encoder_identity = encoder_identity
        self.path = Path(f"{db_path}.text.faiss") if db_path else None
        self.sidecar = Path(f"{db_path}.text.json") if db_path else None
        self.hwm = 0
        self.count = 0
        self.generation = ""
        self._index: Any = None
        self.rebuilt = False  # whether the last sync rebuilt from scratch (for tests and the CLI)
        self._dirty = False
        self._saved_at = 0.0
        self._lock = threading.Lock()

    def _new(self, n_expected: int) -> Any:
        faiss = _faiss()
        if n_expected > HNSW_THRESHOLD:
            base = faiss.IndexHNSWFlat(self.dim, 32, faiss.METRIC_INNER_PRODUCT)
            base.hnsw.efSearch = 128
        else:
            base = faiss.IndexFlatIP(self.dim)
        return faiss.IndexIDMap2(base)

    def sync(self, conn: Any, generation: str) -> None:
        """Make the index equal to the database's instructions: load, verify, catch up or rebuild."""
        with self._lock:
            db_max, db_count = conn.execute("SELECT COALESCE(MAX(id), 0), COUNT(*) FROM instructions").fetchone()
            if self._index is None:
                self._try_load(generation)
            if self._index is not None:
                below = conn.execute("SELECT COUNT(*) FROM instructions WHERE id <= ?", (self.hwm,)).fetchone()[0]
                if self.generation != generation or self.hwm > db_max or below != self.count:
                    self._index = None
            self.rebuilt = self._index is None
            if self._index is None:
                self._index = self._new(db_count)
                self.hwm, self.count, self.generation = 0, 0, generation
            if db_max > self.hwm:
                rows = conn.execute("SELECT id, embedding FROM instructions WHERE id > ? ORDER BY id",
                                    (self.hwm,)).fetchall()
                self._add(rows)
                self._dirty = True
            # Saving is throttled (the file is rewritten whole): a lagging file is caught up on open.
            if self._dirty and (self.rebuilt or time.monotonic() - self._saved_at > SAVE_EVERY_S):
                self._save()

    def flush(self) -> None:
        """Write the index files now if they lag the in-memory index (MemoryStore.close calls it)."""
        with self._lock:
            if self._dirty and self._index is not None:
                self._save()

    def _add(self, rows: list[tuple[int, bytes]]) -> None:
        if not rows:
            return
        ids = np.asarray([r[0] for r in rows], dtype=np.int64)
        vecs = np.stack([np.frombuffer(r[1], dtype=np.float32) for r in rows])
        if vecs.shape[1] != self.dim:

            raise StoreError(f"instruction embeddings have dimension {vecs.shape[1]}, index expects {self.dim}")
        self._index.add_with_ids(np.ascontiguousarray(vecs), ids)
        self.hwm = int(ids.max())
        self.count += len(ids)

    def _try_load(self, generation: str) -> None:
        if not (self.path and self.sidecar and self.path.exists() and self.sidecar.exists()):
            return
        try:
            meta = json.loads(self.sidecar.read_text())
            if meta.get("encoder") != self.encoder_identity or meta.get("dim") != self.dim:
                return
            index = _faiss().read_index(str(self.path))
            if index.ntotal != meta["count"]:
                return
        except (OSError, ValueError, KeyError, RuntimeError):
            return  # unreadable or torn: rebuilt from the database
        self._index = index
        self.hwm, self.count, self.generation = int(meta["hwm"]), int(meta["count"]), str(meta.get("generation", ""))

    def _save(self) -> None:
        if not (self.path and self.sidecar):
            return
        tmp = self.path.with_name(self.path.name + f".tmp{os.getpid()}")
        _faiss().write_index(self._index, str(tmp))
        os.replace(tmp, self.path)
        meta = {"hwm": self.hwm, "count": self.count, "encoder": self.encoder_identity, "dim": self.dim,
                "generation": self.generation}
        tmp_meta = self.sidecar.with_name(self.sidecar.name + f".tmp{os.getpid()}")
        tmp_meta.write_text(json.dumps(meta))
        os.replace(tmp_meta, self.sidecar)
        self._dirty = False
        self._saved_at = time.monotonic()

    def search(self, query: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(scores, instruction ids) of the k nearest instructions, best first; ids -1 are padding."""
        with self._lock:
            if self._index is None or self._index.ntotal == 0:
                return np.zeros(0, dtype=np.float32), np.zeros(0, dtype=np.int64)
            k = min(k, self._index.ntotal)
            scores, ids = self._index.search(np.ascontiguousarray(query.reshape(1, -1), dtype=np.float32), k)
        keep = ids[0] >= 0
        return scores[0][keep], ids[0][keep]

    def __len__(self) -> int:
        return 0 if self._index is None else int(self._index.ntotal)


class _Column:
    """A growable numpy column (amortised doubling), so appending one trajectory is O(its nodes)."""

    def __init__(self, dtype: Any, width: int = 0) -> None:
        self.width = width
        self.buf = np.zeros((1024, width) if width else 1024, dtype=dtype)
        self.size = 0

    def extend(self, values: np.ndarray) -> None:
        need = self.size + len(values)
        if need > len(self.buf):
            cap = max(need, 2 * len(self.buf))
            grown = np.zeros((cap, self.width) if self.width else cap, dtype=self.buf.dtype)
            grown[: self.size] = self.buf[: self.size]
            self.buf = grown
        self.buf[self.size:need] = values
        self.size = need

    @property
    def view(self) -> np.ndarray:
        return self.buf[: self.size]


class NodeCache:
    """Per-node arrays for the visual stage, grouped by instruction id."""

    def __init__(self, visual_dim: int) -> None:
        self.visual_dim = visual_dim
        self._lock = threading.Lock()
        self._reset("")

    def _reset(self, generation: str) -> None:
        self.generation = generation
        self.hwm = 0
        self._node_id = _Column(np.int64)
        self._traj = _Column(np.int64)
        self._instr = _Column(np.int64)
        self._policy = _Column(np.int32)
        self._success = _Column(bool)
        self._bridge = _Column(bool)
        self._vis = _Column(np.float32, self.visual_dim)
        self._has_vis = _Column(bool)
        self.policies: dict[str, int] = {}
        self.groups: dict[int, np.ndarray] = {}  # instruction id -> row indices

    node_id = property(lambda self: self._node_id.view)
    trajectory_id = property(lambda self: self._traj.view)
    instr = property(lambda self: self._instr.view)
    policy = property(lambda self: self._policy.view)
    success = property(lambda self: self._success.view)
    is_bridge = property(lambda self: self._bridge.view)
    vis = property(lambda self: self._vis.view)
    has_vis = property(lambda self: self._has_vis.view)

    def sync(self, conn: Any, generation: str) -> None:
        with self._lock:
            if generation != self.generation:
                self._reset(generation)
            db_max = conn.execute("SELECT COALESCE(MAX(id), 0) FROM nodes").fetchone()[0]
            if db_max <= self.hwm:
                return
            rows = conn.execute(
                """SELECT n.id, n.trajectory_id, n.instruction_id, t.policy, t.success, n.visual_embedding,
                          t.is_bridge
                   FROM nodes n JOIN trajectories t ON t.id = n.trajectory_id
                   WHERE n.id > ? ORDER BY n.id""", (self.hwm,)).fetchall()
            if rows:
                self._append(rows)

    def _append(self, rows: list[tuple[Any, ...]]) -> None:
        n = len(rows)
        ids = np.fromiter((r[0] for r in rows), dtype=np.int64, count=n)
        instr = np.fromiter((r[2] for r in rows), dtype=np.int64, count=n)
        vis = np.zeros((n, self.visual_dim), dtype=np.float32)
        has = np.zeros(n, dtype=bool)
        for i, r in enumerate(rows):
            if r[5] is not None:
                vis[i] = np.frombuffer(r[5], dtype=np.float32)
                has[i] = True
        start = self._node_id.size
        self._node_id.extend(ids)
        self._traj.extend(np.fromiter((r[1] for r in rows), dtype=np.int64, count=n))
        self._instr.extend(instr)
        self._policy.extend(np.fromiter((self.policies.setdefault(r[3], len(self.policies)) for r in rows),
                                        dtype=np.int32, count=n))
        self._success.extend(np.fromiter((bool(r[4]) for r in rows), dtype=bool, count=n))
        self._bridge.extend(np.fromiter((bool(r[6]) for r in rows), dtype=bool, count=n))
        self._vis.extend(vis)
        self._has_vis.extend(has)
        order = np.argsort(instr, kind="stable")
        uniq, first = np.unique(instr[order], return_index=True)
        bounds = [*first.tolist(), n]
        for j, iid in enumerate(uniq.tolist()):
            new_rows = order[bounds[j]:bounds[j + 1]] + start
            old = self.groups.get(iid)
            self.groups[iid] = new_rows if old is None else np.concatenate([old, new_rows])
        self.hwm = int(ids.max())

    def candidates(self, instruction_ids: np.ndarray, policy: str | None, success_only: bool,
                   k_text: int, include_bridges: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Rows of the nodes of the best instructions (in the given order) until at least k_text
        pass the filters; returns (rows, index into instruction_ids giving each row's rank)."""
        with self._lock:
            code = self.policies.get(policy) if policy is not None else None
            if policy is not None and code is None:
                return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
            pol, succ, bridge = self.policy, self.success, self.is_bridge
            chosen, ranks, total = [], [], 0
            for rank, iid in enumerate(instruction_ids.tolist()):
                rows = self.groups.get(iid)
                if rows is None:
                    continue
                if code is not None:
                    rows = rows[pol[rows] == code]
                if success_only:
                    rows = rows[succ[rows]]
                if not include_bridges:
                    rows = rows[~bridge[rows]]
                if len(rows) == 0:
                    continue
                chosen.append(rows)
                ranks.append(np.full(len(rows), rank))
                total += len(rows)
                if total >= k_text:
                    break
        if not chosen:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        return np.concatenate(chosen), np.concatenate(ranks)

    def nbytes(self) -> int:
        cols = (self._node_id, self._traj, self._instr, self._policy, self._success, self._bridge, self._vis,
                self._has_vis)
        return int(sum(c.buf.nbytes for c in cols) + sum(g.nbytes for g in self.groups.values()))
