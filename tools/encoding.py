"""The encoded forms of answers a tool's fast path hands back again, kept by identity (Tool.run uses it,
so every transport serves a cached answer without dumping it again)."""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Any


class EncodingCache:
    """The encoded forms (structured dict, JSON text) of answers a fast path handed back, by identity.

    Why: a fast path serves a cached answer; while it hands back the very same instance (a policy card
    unchanged on disk), dumping it again each call (~40 µs for a 9 KB card) buys nothing. A fast path
    that returns an instance again promises it is unchanged (cached answers are read-only; a changed one
    is a new instance). Entries hold the instance, so its id cannot be reused while it is remembered;
    the least recently used go beyond ``size``. The structured dict is shared by every call that
    serves it: transports only serialize it (the in-process client gets a dumped copy).
    """

    def __init__(self, size: int = 32):
        self.size = size
        self._entries: OrderedDict[int, tuple[Any, dict[str, Any], str]] = OrderedDict()
        # One server object may be served by loops in several threads (HTTP in uvicorn's thread and an
        # in-process client): an uncontended lock costs far less than the dump it saves.
        self._lock = threading.Lock()

    def get(self, result: Any) -> tuple[dict[str, Any], str] | None:
        with self._lock:
            hit = self._entries.get(id(result))
            if hit is None or hit[0] is not result:
                return None
            self._entries.move_to_end(id(result))
            return hit[1], hit[2]

    def put(self, result: Any, encoded: tuple[dict[str, Any], str]) -> None:
        with self._lock:
            self._entries[id(result)] = (result, *encoded)
            self._entries.move_to_end(id(result))
            while len(self._entries) > self.size:
                self._entries.popitem(last=False)
