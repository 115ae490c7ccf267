"""Linked-node trajectory memory: SQLite store, faiss indices, encoders, retrieval, statistics.

Entry points: :class:`memory_store.db.MemoryStore`, :func:`open_default_store` (what the server's
'memory' service factory calls), the records in :mod:`memory_store.records`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from core.paths import data_home
from memory_store.db import MemoryStore
from memory_store.encoders import default_visual_encoder, shared_text_encoder

if TYPE_CHECKING:
    from memory_store.db import MemoryStore


def default_path() -> Path:
    """$ROBOHARNESS_MEMORY_DB, else $ROBOHARNESS_HOME/memory.sqlite."""

    override = os.environ.get("ROBOHARNESS_MEMORY_DB")
    return Path(override) if override else data_home() / "memory.sqlite"


def open_default_store(path: str | Path | None = None, *, reembed: bool = False) -> MemoryStore:
    """Open (creating if absent) the memory bank with the default encoders: MiniLM text, and the
    shipped CNN or the SigLIP2+DINOv2 plugin (ROBOHARNESS_VISUAL_ENCODER=foundation) for images."""

    return MemoryStore(path or default_path(), shared_text_encoder(), default_visual_encoder(), reembed=reembed)
