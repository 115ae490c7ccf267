"""Linked-node trajectory memory: SQLite or PostgreSQL store, faiss indices, encoders, retrieval, statistics.

Entry points: :class:`memory_store.db.MemoryStore`, :func:`open_default_store` (what the server's
'memory' service factory calls), the records in :mod:`memory_store.records`.

Which bank: ``$ROBOHARNESS_MEMORY_URL`` (``postgresql://...``, one bank for many machines), else
``$ROBOHARNESS_MEMORY_DB`` (a SQLite file), else ``$ROBOHARNESS_HOME/memory.sqlite``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from core.errors import InvalidInput
from core.paths import data_home
from memory_store.db import MemoryStore
from memory_store.encoders import default_visual_encoder, shared_text_encoder
from memory_store.postgres import is_postgres_url, redact

if TYPE_CHECKING:
    from memory_store.db import MemoryStore


def default_path() -> Path:
    """$ROBOHARNESS_MEMORY_DB, else $ROBOHARNESS_HOME/memory.sqlite."""

    override = os.environ.get("ROBOHARNESS_MEMORY_DB")
    return Path(override) if override else data_home() / "memory.sqlite"


def default_location() -> str | Path:
    """$ROBOHARNESS_MEMORY_URL (a PostgreSQL bank), else :func:`default_path`."""

    url = os.environ.get("ROBOHARNESS_MEMORY_URL")
    if url:
        if not is_postgres_url(url):
            raise InvalidInput(f"ROBOHARNESS_MEMORY_URL must start with postgresql://, got {redact(url)!r}; "
                               "a SQLite file is named by ROBOHARNESS_MEMORY_DB", field="ROBOHARNESS_MEMORY_URL")
        return url
    return default_path()


def open_default_store(location: str | Path | None = None, *, reembed: bool = False) -> MemoryStore:
    """Open (creating if absent) the memory bank with the default encoders: MiniLM text, and the
    shipped CNN or the SigLIP2+DINOv2 plugin (ROBOHARNESS_VISUAL_ENCODER=foundation) for images.
    ``location``: a SQLite path or a PostgreSQL URL; default :func:`default_location`."""

    return MemoryStore(location or default_location(), shared_text_encoder(), default_visual_encoder(),
                       reembed=reembed)
