"""MemoryStore: the linked-node trajectory memory M over SQLite (the embedded default) or PostgreSQL.

The location picks the backend (memory_store/backends.py): a file path is SQLite, a
``postgresql://`` URL a bank shared by many processes on many machines. Both hold the same tables
(memory_store/schema.py) and behave the same; the faiss instruction index and the node cache live
in each process, caught up from the tables (saved beside a SQLite file, rebuilt from the table on
opening a PostgreSQL bank).

A trajectory is written in one transaction together with its nodes (prev/next links set at insert),
its new unique instructions and its statistics cell; a crash at any point leaves either all of it or
none. Embeddings are computed before the transaction so the write lock is held only for the insert.
Each embedding's encoder (name, version) is stored; a store refuses to mix encoder versions unless
it is opened with ``reembed=True``, which re-embeds every stored instruction and image.

Policy banks M_i are views by policy: ``store.bank("tamp")`` or ``policy=`` on every query.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Literal

import numpy as np

from core.errors import InvalidInput, StoreError
from memory_store import schema, stats
from memory_store.backends import open_backend
from memory_store.db_encoders import EncoderBookkeeping
from memory_store.encoders import Encoder, identity, normalize_rows
from memory_store.images import decode_png, encode_png
from memory_store.index import InstructionIndex, NodeCache
from memory_store.records import DUPLICATE_COLUMNS, TrajectoryRecord
from memory_store.retrieval import retrieve
from memory_store.rows import (  # noqa: F401 (Node and the errors are part of this module's API)
    _NODE_SQL,
    Node,
    NodeWindow,
    Trajectory,
    UnknownNode,
    UnknownTrajectory,
    _node,
)

ImageMode = Literal["blob", "file", "none"]


class MemoryStore(EncoderBookkeeping):
    """The memory bank. Thread-safe within a process; several processes may open the same bank.

    ``location``: a SQLite file path, or a ``postgresql://`` URL (memory_store/postgres.py)."""

    def __init__(self, location: str | Path, text_encoder: Encoder, visual_encoder: Encoder, *,
                 image_mode: ImageMode = "blob", reembed: bool = False) -> None:
        self.text_encoder = text_encoder
        self.visual_encoder = visual_encoder
        if image_mode not in ("blob", "file", "none"):
            raise InvalidInput(f"image_mode must be blob, file or none, got {image_mode!r}", field="image_mode")
        self.image_mode = image_mode
        self._lock = threading.RLock()
        self._db = open_backend(location)
        self.location = self._db.location  # what to show a person: the file, or the URL without password
        self.path = self._db.local_path  # None for a server: nothing is kept in files beside it
        self._conn = self._db.conn
        if self.path is None and image_mode == "file":
            self._db.close()
            raise InvalidInput("image_mode='file' keeps images in files beside a SQLite database; a PostgreSQL "
                               "bank is shared by many machines, so it stores them in the table (blob)",
                               field="image_mode")
        self.images_dir = self.path.with_name(self.path.name + ".images") if self.path is not None else None
        try:
            self._text_enc_id = self._encoder_id(text_encoder)
            self._vis_enc_id = self._encoder_id(visual_encoder)
            self._check_encoders(reembed)
            self.text_index = InstructionIndex(self.path, text_encoder.dim, identity(text_encoder))
            self.node_cache = NodeCache(visual_encoder.dim)
            self._data_version: object = None
            self.sync_indices(force=True)
        except BaseException:
            self._db.close()
            raise

    # ---- lifecycle -------------------------------------------------------------------------
    def close(self) -> None:
        with self._lock:
            try:
                self.text_index.flush()
            finally:
                self._db.close()

    def __enter__(self) -> MemoryStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def _write(self) -> Iterator[Any]:
        """One transaction holding the bank's write lock, taken up front (the backend's ``write``)."""
        with self._lock, self._db.write() as conn:
            yield conn

    def _meta(self, key: str) -> str | None:
        row = self._conn.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else row[0]

    def get_meta(self, key: str) -> str | None:
        """A free key/value note kept in the database (e.g. which seed plans were run)."""
        with self._lock:
            return self._meta(f"user:{key}")

    def set_meta(self, key: str, value: str) -> None:
        with self._write() as c:
            c.execute(
                "INSERT INTO meta(key, value) VALUES (?, ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value",
                (f"user:{key}", str(value)),
            )

    def generation(self) -> str:
        """Changes whenever stored rows change other than by appending (re-embedding)."""
        return self._meta("generation") or ""

    def sync_indices(self, force: bool = False) -> None:
        """Bring the faiss instruction index and the node cache in line with the database.

        The backend's change token changes when another connection commits, so an unchanged
        value (and no write of our own since) means there is nothing to catch up on."""
        with self._lock:
            version = self._db.change_token()
            if not force and version == self._data_version:
                return
            self._data_version = version
            gen = self.generation()
            self.text_index.sync(self._conn, gen)
            self.node_cache.sync(self._conn, gen)

    # ---- writing ---------------------------------------------------------------------------
    def add_trajectory(self, record: TrajectoryRecord, *, text_embeddings: dict[str, np.ndarray] | None = None,
                       visual_embeddings: np.ndarray | None = None, key: str | None = None) -> int:
        """Validate, embed and insert one rollout atomically; returns the trajectory id.

        ``key`` (records.content_key) makes the insert idempotent: a rollout already stored under it
        is not stored again and its id is returned; the key is written in the same transaction as the
        rollout, so a crash leaves either both or neither. ``text_embeddings`` (instruction -> vector)
        and ``visual_embeddings`` (one row per node, NaN rows for none) may be supplied when computed
        elsewhere by the store's own encoders."""
        if key is not None and (known_id := self.trajectory_for_key(key)) is not None:
            return known_id
        record.validate()
        n = len(record.nodes)
        texts = list(dict.fromkeys(nd.instruction for nd in record.nodes))
        with self._lock:
            known = {r[0]: r[1] for r in self._conn.execute(
                f"SELECT text, id FROM instructions WHERE text IN ({','.join('?' * len(texts))})", texts)}
        new_texts = [t for t in texts if t not in known]
        if text_embeddings is not None:
            missing = [t for t in new_texts if t not in text_embeddings]
            if missing:
                raise InvalidInput(f"text_embeddings lacks {missing[:3]}", field="text_embeddings")
            new_vecs = normalize_rows(np.stack([text_embeddings[t] for t in new_texts])) if new_texts else None
        else:
            new_vecs = self.text_encoder.encode(new_texts) if new_texts else None
        if new_vecs is not None and new_vecs.shape[1] != self.text_encoder.dim:
            raise InvalidInput(f"text embeddings must have dimension {self.text_encoder.dim}", field="text_embeddings")
        vis = self._visual_rows(record, visual_embeddings)
        pngs = [encode_png(nd.image) if nd.image is not None and self.image_mode != "none" else None
                for nd in record.nodes]
        ctx = record.context_key()
        now = time.time()
        with self._write() as c:
            if key is not None:  # another process may have stored it since we looked
                row = c.execute("SELECT id FROM trajectories WHERE content_key = ?", (key,)).fetchone()
                if row is not None:
                    return int(row[0])
            for t, v in zip(new_texts, new_vecs if new_vecs is not None else [], strict=True):
                # Another process may have added it since we looked: keep theirs (same encoder).
                c.execute("INSERT INTO instructions(text, encoder_id, embedding) VALUES (?, ?, ?) "
                          "ON CONFLICT(text) DO NOTHING", (t, self._text_enc_id, v.tobytes()))
            ids = {r[0]: r[1] for r in c.execute(
                f"SELECT text, id FROM instructions WHERE text IN ({','.join('?' * len(texts))})", texts)}
            traj_id = int(c.execute(
                """INSERT INTO trajectories(policy, instruction, skill, success, scene, objects, perturbation,
                   context_json, is_bridge, duration_s, n_nodes, created_at, content_key)
                   VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?) RETURNING id""",
                (record.policy, record.instruction, record.skill, int(record.success), ctx["scene"],
                 ctx["objects"], ctx["perturbation"], json.dumps(record.context, sort_keys=True, default=str),
                 int(record.is_bridge), record.duration_s, n, now, key)).fetchone()[0])
            # The write lock is held, so node ids base+1 … base+n are ours: links can be set on insert.
            base = c.execute("SELECT COALESCE(MAX(id), 0) FROM nodes").fetchone()[0]
            rows = []
            for i, nd in enumerate(record.nodes):
                nid = base + 1 + i
                png, path = pngs[i], None
                if png is not None and self.image_mode == "file":
                    path = self._write_image_file(traj_id, i, png)
                    png = None
                rows.append((nid, traj_id, i, ids[nd.instruction], float(nd.t),
                             np.asarray(nd.robot_state, dtype=np.float32).tobytes(), png, path,
                             self._vis_enc_id if vis[i] is not None else None, vis[i],
                             nid - 1 if i > 0 else None, nid + 1 if i < n - 1 else None,
                             json.dumps(nd.extra, sort_keys=True, default=_json_default)))
            c.executemany(
                """INSERT INTO nodes(id, trajectory_id, step_index, instruction_id, t, robot_state, image_png,
                   image_path, visual_encoder_id, visual_embedding, prev_id, next_id, extra_json)
                   VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?)""", rows)
            stats.record(c, {"policy": record.policy, "skill": record.skill, **ctx}, record.success,
                         record.duration_s)
        self.sync_indices(force=True)
        return traj_id

    def trajectory_for_key(self, key: str) -> int | None:
        """The id of the rollout stored under a content key, None if there is none."""
        with self._lock:
            row = self._conn.execute("SELECT id FROM trajectories WHERE content_key = ?", (key,)).fetchone()
        return None if row is None else int(row[0])

    def _visual_rows(self, record: TrajectoryRecord, given: np.ndarray | None) -> list[bytes | None]:
        n = len(record.nodes)
        if given is not None:
            arr = np.asarray(given, dtype=np.float32)
            if arr.shape != (n, self.visual_encoder.dim):
                raise InvalidInput(f"visual_embeddings must be ({n}, {self.visual_encoder.dim})",
                                   field="visual_embeddings")
            missing = np.isnan(arr).any(axis=1)
            unit = normalize_rows(np.nan_to_num(arr))
            return [None if missing[i] else unit[i].tobytes() for i in range(n)]
        with_img = [i for i, nd in enumerate(record.nodes) if nd.image is not None]
        out: list[bytes | None] = [None] * n
        if with_img:
            vecs = self.visual_encoder.encode([record.nodes[i].image for i in with_img])
            for i, v in zip(with_img, vecs, strict=True):
                out[i] = v.tobytes()
        return out

    def _write_image_file(self, traj_id: int, step: int, png: bytes) -> str:
        folder = self._image_file(f"{traj_id:08d}")
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{step:05d}.png"
        path.write_bytes(png)
        return str(path.relative_to(folder.parent))

    def _image_file(self, relative: str) -> Path:
        if self.images_dir is None:  # only a SQLite bank in image_mode='file' writes image paths
            raise StoreError(f"{self.location} keeps no image files", details={"path": relative})
        return self.images_dir / relative

    # ---- reading ---------------------------------------------------------------------------
    def get_node(self, node_id: int, window: int = 0) -> NodeWindow:
        """A node with its temporal neighbours: steps step_index - window … + window of its trajectory."""
        if window < 0:
            raise InvalidInput("window must be >= 0", field="window")
        with self._lock:
            row = self._conn.execute(_NODE_SQL + " WHERE n.id = ?", (int(node_id),)).fetchone()
            if row is None:
                raise UnknownNode(str(node_id), hint="node ids come from retrieve_memory results")
            node = _node(row)
            rows = self._conn.execute(
                _NODE_SQL + " WHERE n.trajectory_id = ? AND n.step_index BETWEEN ? AND ? ORDER BY n.step_index",
                (node.trajectory_id, node.step_index - window, node.step_index + window)).fetchall()
        return NodeWindow(node, [_node(r) for r in rows])

    def get_image(self, node_id: int) -> np.ndarray | None:
        with self._lock:
            row = self._conn.execute("SELECT image_png, image_path FROM nodes WHERE id = ?", (int(node_id),)).fetchone()
        if row is None:
            raise UnknownNode(str(node_id))
        return self._load_image(row[0], row[1])

    def get_image_png(self, node_id: int) -> bytes | None:
        with self._lock:
            row = self._conn.execute("SELECT image_png, image_path FROM nodes WHERE id = ?", (int(node_id),)).fetchone()
        if row is None:
            raise UnknownNode(str(node_id))
        if row[0] is not None:
            return bytes(row[0])
        if row[1] is not None:
            return self._image_file(row[1]).read_bytes()
        return None

    def _load_image(self, png: bytes | None, path: str | None) -> np.ndarray | None:
        if png is not None:
            return decode_png(png)
        if path is not None:
            return decode_png(self._image_file(path).read_bytes())
        return None

    def get_trajectory_info(self, trajectory_id: int) -> Trajectory:
        """The trajectory's record without its nodes."""
        with self._lock:
            t = self._trajectory_rows(" WHERE t.id = ?", (int(trajectory_id),))
        if not t:
            raise UnknownTrajectory(str(trajectory_id))
        return t[0]

    def get_trajectory(self, trajectory_id: int) -> tuple[Trajectory, list[Node]]:
        with self._lock:
            t = self._trajectory_rows(" WHERE t.id = ?", (int(trajectory_id),))
            if not t:
                raise UnknownTrajectory(str(trajectory_id))
            rows = self._conn.execute(_NODE_SQL + " WHERE n.trajectory_id = ? ORDER BY n.step_index",
                                      (int(trajectory_id),)).fetchall()
        return t[0], [_node(r) for r in rows]

    def list_trajectories(self, *, policy: str | None = None, skill: str | None = None,
                          success: bool | None = None, is_bridge: bool | None = None,
                          limit: int = 100) -> list[Trajectory]:
        where: list[str] = []
        args: list[Any] = []
        for col, val in (("policy", policy), ("skill", skill)):
            if val is not None:
                where.append(f"t.{col} = ?")
                args.append(val)
        for col, flag in (("success", success), ("is_bridge", is_bridge)):
            if flag is not None:
                where.append(f"t.{col} = ?")
                args.append(int(flag))
        sql = (" WHERE " + " AND ".join(where) if where else "") + " ORDER BY t.id DESC LIMIT ?"
        with self._lock:
            return self._trajectory_rows(sql, (*args, int(limit)))

    def _trajectory_rows(self, tail: str, args: Sequence[Any]) -> list[Trajectory]:
        rows = self._conn.execute(
            """SELECT t.id, t.policy, t.instruction, t.skill, t.success, t.context_json, t.is_bridge,
                      t.duration_s, t.n_nodes, t.created_at,
                      (SELECT MIN(id) FROM nodes WHERE trajectory_id = t.id) FROM trajectories t""" + tail,
            tuple(args)).fetchall()
        return [Trajectory(int(r[0]), r[1], r[2], r[3], bool(r[4]), json.loads(r[5]), bool(r[6]), r[7],
                           int(r[8]), float(r[9]), int(r[10])) for r in rows]

    def counts(self) -> dict[str, int]:
        with self._lock:
            c = self._conn
            return {"trajectories": c.execute("SELECT COUNT(*) FROM trajectories").fetchone()[0],
                    "nodes": c.execute("SELECT COUNT(*) FROM nodes").fetchone()[0],
                    "instructions": c.execute("SELECT COUNT(*) FROM instructions").fetchone()[0],
                    "policies": c.execute("SELECT COUNT(DISTINCT policy) FROM trajectories").fetchone()[0]}

    def policies(self) -> list[str]:
        with self._lock:
            return [r[0] for r in self._conn.execute("SELECT DISTINCT policy FROM trajectories ORDER BY policy")]

    def statistics(self, *, policy: str | None = None, skill: str | None = None, scene: str | None = None,
                   objects: str | None = None, perturbation: str | None = None,
                   group_by: Sequence[str] = ("policy", "skill")) -> list[stats.PolicyStat]:
        """Successes, failures, durations and the Beta(1+s, 1+f) posterior per group."""
        with self._lock:
            return stats.query(self._conn, {"policy": policy, "skill": skill, "scene": scene,
                                            "objects": objects, "perturbation": perturbation}, tuple(group_by))

    def integrity(self) -> dict[str, Any]:
        """The engine's own integrity check (SQLite's full check and foreign keys) plus the memory's
        own invariants."""
        with self._lock:
            c = self._conn
            problems: list[str] = self._db.engine_problems()
            bad_count = c.execute("""SELECT COUNT(*) FROM trajectories t WHERE n_nodes !=
                                     (SELECT COUNT(*) FROM nodes n WHERE n.trajectory_id = t.id)""").fetchone()[0]
            if bad_count:
                problems.append(f"{bad_count} trajectories whose node count disagrees with their nodes")
            bad_links = c.execute("""SELECT COUNT(*) FROM nodes a LEFT JOIN nodes b ON b.id = a.next_id
                                     WHERE a.next_id IS NOT NULL AND (b.id IS NULL OR b.prev_id != a.id
                                     OR b.trajectory_id != a.trajectory_id OR b.step_index != a.step_index + 1)
                                  """).fetchone()[0]
            if bad_links:
                problems.append(f"{bad_links} broken prev/next links")
            s_tot = c.execute("SELECT COALESCE(SUM(successes + failures), 0) FROM stats").fetchone()[0]
            t_tot = c.execute("SELECT COUNT(*) FROM trajectories").fetchone()[0]
            if s_tot != t_tot:
                problems.append(f"statistics count {s_tot} outcomes but there are {t_tot} trajectories")
            columns = ", ".join(DUPLICATE_COLUMNS)
            first, last = ("(SELECT robot_state FROM nodes n WHERE n.trajectory_id = t.id AND n.step_index = "
                           + at + ")" for at in ("0", "t.n_nodes - 1"))
            ids_of = "GROUP_CONCAT(id)" if self._db.dialect == "sqlite" else "string_agg(CAST(id AS TEXT), ',')"
            copies = c.execute(f"""SELECT {ids_of} FROM trajectories t
                                   GROUP BY {columns}, {first}, {last} HAVING COUNT(*) > 1""").fetchall()
            if copies:
                ids = [sorted(int(i) for i in row[0].split(",")) for row in copies]
                problems.append(f"{sum(len(g) - 1 for g in ids)} trajectories stored more than once (same "
                                f"{columns} and first and last robot states): ids {ids[:10]}"
                                + (" ..." if len(ids) > 10 else ""))
        return {"ok": not problems, "problems": problems, "schema_version": schema.SCHEMA_VERSION,
                **self.counts()}

    # ---- retrieval (memory_store.retrieval holds the algorithm) ----------------------------
    def retrieve(self, instruction: str, image: np.ndarray | None = None, **kwargs: Any) -> list[Any]:

        return retrieve(self, instruction, image, **kwargs)

    def bank(self, policy: str) -> PolicyBank:
        return PolicyBank(self, policy)


class PolicyBank:
    """M_i: the memory restricted to one policy's trajectories."""

    def __init__(self, store: MemoryStore, policy: str) -> None:
        self.store, self.policy = store, policy

    def retrieve(self, instruction: str, image: np.ndarray | None = None, **kwargs: Any) -> list[Any]:
        return self.store.retrieve(instruction, image, policy=self.policy, **kwargs)

    def trajectories(self, **kwargs: Any) -> list[Trajectory]:
        return self.store.list_trajectories(policy=self.policy, **kwargs)

    def statistics(self, **kwargs: Any) -> list[stats.PolicyStat]:
        return self.store.statistics(policy=self.policy, **kwargs)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


