"""Encoder bookkeeping of the MemoryStore: which encoder (kind, name, version, dimension) made each
stored embedding, the refusal to mix versions, and re-embedding everything when asked.

A mixin on purpose: these methods work on the store's own connection and write lock
(``_conn``, ``_write``, ``_meta``, ``_load_image``), so they live with the store's state while
keeping memory_store/db.py to what is stored and read.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import StoreError
from memory_store.encoders import Encoder, identity


class EncoderBookkeeping:
    path: Path | None
    location: str
    text_encoder: Encoder
    visual_encoder: Encoder
    _conn: Any  # the backend's connection (memory_store/backends.py)
    _text_enc_id: int
    _vis_enc_id: int

    # Provided by the store this mixin is part of (memory_store.db.MemoryStore).
    _write: Callable[[], AbstractContextManager[Any]]
    _meta: Callable[[str], str | None]
    _load_image: Callable[[bytes | None, str | None], np.ndarray | None]

    def _encoder_id(self, enc: Encoder) -> int:
        # Read first and write only when missing: opening must not wait for another writer's lock.
        sql = "SELECT id, dim FROM encoders WHERE kind = ? AND name = ? AND version = ?"
        row = self._conn.execute(sql, (enc.kind, enc.name, enc.version)).fetchone()
        if row is None:
            with self._write() as c:
                c.execute("INSERT INTO encoders(kind, name, version, dim) VALUES (?, ?, ?, ?) ON CONFLICT DO NOTHING",
                          (enc.kind, enc.name, enc.version, enc.dim))
                row = c.execute(sql, (enc.kind, enc.name, enc.version)).fetchone()
        if row[1] != enc.dim:
            raise StoreError(f"encoder {identity(enc)} is registered with dimension {row[1]}, not {enc.dim}")
        return int(row[0])

    def _check_encoders(self, reembed: bool) -> None:
        for kind, enc in (("text", self.text_encoder), ("visual", self.visual_encoder)):
            stored = self._meta(f"{kind}_encoder")
            if stored is None:
                with self._write() as c:
                    c.execute("INSERT INTO meta(key, value) VALUES (?, ?) ON CONFLICT DO NOTHING",
                              (f"{kind}_encoder", identity(enc)))
                stored = self._meta(f"{kind}_encoder")
            if stored != identity(enc):
                if not reembed:
                    raise StoreError(
                        f"{self.location} holds {kind} embeddings from {stored}; this store was opened with "
                        f"{identity(enc)}. Mixing encoder versions is refused: open it with the same "
                        "encoder, or with reembed=True to re-embed everything stored.",
                        details={"stored": stored, "requested": identity(enc), "kind": kind},
                    )
                self._reembed(kind)

    def _reembed(self, kind: str) -> None:
        """Re-encode every stored instruction (text) or stored image (visual) with the current encoder."""
        updates: list[tuple[int | None, bytes | None, int]] = []
        if kind == "text":
            rows = self._conn.execute("SELECT id, text FROM instructions").fetchall()
            vecs = self.text_encoder.encode([r[1] for r in rows]) if rows else np.zeros((0, 1))
            updates = [
                (self._text_enc_id, v.astype(np.float32).tobytes(), r[0]) for r, v in zip(rows, vecs, strict=True)
            ]
            sql = "UPDATE instructions SET encoder_id = ?, embedding = ? WHERE id = ?"
        else:
            rows = self._conn.execute("SELECT id, image_png, image_path FROM nodes").fetchall()
            for r in rows:
                img = self._load_image(r[1], r[2])
                vec = self.visual_encoder.encode([img])[0].tobytes() if img is not None else None
                updates.append((self._vis_enc_id if vec is not None else None, vec, r[0]))
            sql = "UPDATE nodes SET visual_encoder_id = ?, visual_embedding = ? WHERE id = ?"
        enc = self.text_encoder if kind == "text" else self.visual_encoder
        with self._write() as c:
            c.executemany(sql, updates)
            for key, value in ((f"{kind}_encoder", identity(enc)), ("generation", uuid.uuid4().hex)):
                c.execute(
                    "INSERT INTO meta(key, value) VALUES (?, ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value",
                    (key, value),
                )

