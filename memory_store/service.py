"""The composition root's factory for the 'memory' service (named in server/services.py)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from memory_store import open_default_store

if TYPE_CHECKING:
    from memory_store.db import MemoryStore


def open_default_memory() -> MemoryStore:
    """The memory bank at $ROBOHARNESS_MEMORY_URL, $ROBOHARNESS_MEMORY_DB or $ROBOHARNESS_HOME/memory.sqlite."""

    return open_default_store()
