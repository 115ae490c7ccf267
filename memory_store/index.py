"""Search structures kept beside the database and brought back in line with it.

- :class:`InstructionIndex`: faiss inner product over the unit text embeddings of *unique*
  instructions (thousands of rows, not millions of nodes), ids = ``instructions.id``. Persisted as
  ``<db>.text.faiss`` plus a JSON sidecar holding a high-water mark (largest id indexed), the row
  count and the encoder identity. Instructions are append-only, so on open the index is verified
  against the database and caught up (ids above the mark) or rebuilt (anything inconsistent). It is
  saved only after the database commits, so after a crash it can lag the database, never lead it.
- :class:`NodeCache`: the visual stage's arrays (node id, instruction id, policy, success, visual
  embedding) grouped by instruction, loaded from the database and extended by node-id high-water
  mark before each search, so writes from other processes are seen.

Above ``HNSW_THRESHOLD`` instructions the text index switches from exact flat search to HNSW.
"""

from __future__ import annotations

import json
import os
import sqlite3
import threading
from pathlib import Path
from typing import Any

import numpy as np

HNSW_THRESHOLD = 50_000


def _faiss() -> Any:
    import faiss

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
        self._lock = threading.Lock()

    def _new(self, n_expected: int) -> Any:
        faiss = _faiss()
        if n_expected > HNSW_THRESHOLD:
            base = faiss.IndexHNSWFlat(self.dim, 32, faiss.METRIC_INNER_PRODUCT)
            base.hnsw.efSearch = 128
        else:
            base = faiss.IndexFlatIP(self.dim)
        return faiss.IndexIDMap2(base)

    def sync(self, conn: sqlite3.Connection, generation: str) -> None:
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
                self._save()

    def _add(self, rows: list[tuple[int, bytes]]) -> None:
        if not rows:
            return
        ids = np.asarray([r[0] for r in rows], dtype=np.int64)
        vecs = np.stack([np.frombuffer(r[1], dtype=np.float32) for r in rows])
        if vecs.shape[1] != self.dim:
            from core.errors import StoreError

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


class NodeCache:
    """Per-node arrays for the visual stage, grouped by instruction id."""

    def __init__(self, visual_dim: int) -> None:
        self.visual_dim = visual_dim
        self.hwm = 0
        self.generation = ""
        self.node_id = np.zeros(0, dtype=np.int64)
        self.instr = np.zeros(0, dtype=np.int64)
        self.policy = np.zeros(0, dtype=np.int32)
        self.success = np.zeros(0, dtype=bool)
        self.vis = np.zeros((0, visual_dim), dtype=np.float32)
        self.has_vis = np.zeros(0, dtype=bool)
        self.policies: dict[str, int] = {}
        self.groups: dict[int, np.ndarray] = {}  # instruction id -> row indices
        self._lock = threading.Lock()

    def sync(self, conn: sqlite3.Connection, generation: str) -> None:
        with self._lock:
            if generation != self.generation:
                self.__init__(self.visual_dim)  # type: ignore[misc]
                self.generation = generation
            db_max = conn.execute("SELECT COALESCE(MAX(id), 0) FROM nodes").fetchone()[0]
            if db_max <= self.hwm:
                return
            rows = conn.execute(
                """SELECT n.id, n.instruction_id, t.policy, t.success, n.visual_embedding
                   FROM nodes n JOIN trajectories t ON t.id = n.trajectory_id
                   WHERE n.id > ? ORDER BY n.id""", (self.hwm,)).fetchall()
            if rows:
                self._append(rows)

    def _append(self, rows: list[tuple[Any, ...]]) -> None:
        n = len(rows)
        ids = np.fromiter((r[0] for r in rows), dtype=np.int64, count=n)
        instr = np.fromiter((r[1] for r in rows), dtype=np.int64, count=n)
        pol = np.fromiter((self.policies.setdefault(r[2], len(self.policies)) for r in rows), dtype=np.int32, count=n)
        succ = np.fromiter((bool(r[3]) for r in rows), dtype=bool, count=n)
        vis = np.zeros((n, self.visual_dim), dtype=np.float32)
        has = np.zeros(n, dtype=bool)
        for i, r in enumerate(rows):
            if r[4] is not None:
                vis[i] = np.frombuffer(r[4], dtype=np.float32)
                has[i] = True
        start = len(self.node_id)
        self.node_id = np.concatenate([self.node_id, ids])
        self.instr = np.concatenate([self.instr, instr])
        self.policy = np.concatenate([self.policy, pol])
        self.success = np.concatenate([self.success, succ])
        self.vis = np.concatenate([self.vis, vis]) if start else vis
        self.has_vis = np.concatenate([self.has_vis, has])
        order = np.argsort(instr, kind="stable")
        uniq, first = np.unique(instr[order], return_index=True)
        bounds = list(first) + [n]
        for j, iid in enumerate(uniq):
            new_rows = order[bounds[j]:bounds[j + 1]] + start
            old = self.groups.get(int(iid))
            self.groups[int(iid)] = new_rows if old is None else np.concatenate([old, new_rows])
        self.hwm = int(ids.max())

    def candidates(self, instruction_ids: np.ndarray, policy: str | None, success_only: bool,
                   k_text: int) -> tuple[np.ndarray, np.ndarray]:
        """Rows of the nodes of the best instructions (in the given order) until at least k_text
        pass the filters; returns (rows, index into instruction_ids giving each row's rank)."""
        with self._lock:
            code = self.policies.get(policy) if policy is not None else None
            if policy is not None and code is None:
                return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
            chosen, ranks, total = [], [], 0
            for rank, iid in enumerate(instruction_ids):
                rows = self.groups.get(int(iid))
                if rows is None:
                    continue
                if code is not None:
                    rows = rows[self.policy[rows] == code]
                if success_only:
                    rows = rows[self.success[rows]]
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
        return int(sum(a.nbytes for a in (self.node_id, self.instr, self.policy, self.success, self.vis,
                                          self.has_vis)) + sum(g.nbytes for g in self.groups.values()))
