"""The SSE events of MCP over streamable HTTP, kept so a client that lost its stream can resume it.

With an event store the SDK's transport starts every SSE stream with a *priming* event (an id, empty
data, and ``retry``: how long to wait before reconnecting), and answers a reconnection carrying
``Last-Event-ID`` with the events after it (SEP-1699). Without one it sends neither, and a client whose
connection drops mid-call has nothing to resume from.

Bounded: the newest ``max_events`` events are kept, in memory (a client reconnects within seconds; a
stream older than that is gone, and its client starts over).
"""

from __future__ import annotations

import itertools
import threading
from collections import OrderedDict

from mcp.server.streamable_http import EventCallback, EventId, EventMessage, EventStore, StreamId
from mcp_types import JSONRPCMessage

RETRY_MS = 1000  # what the priming event tells a client to wait before it reconnects


class BoundedEventStore(EventStore):
    def __init__(self, max_events: int = 2048):
        self.max_events = max_events
        self._events: OrderedDict[EventId, tuple[StreamId, JSONRPCMessage | None]] = OrderedDict()
        self._ids = itertools.count(1)
        self._lock = threading.Lock()

    async def store_event(self, stream_id: StreamId, message: JSONRPCMessage | None) -> EventId:
        with self._lock:
            event_id = str(next(self._ids))
            self._events[event_id] = (stream_id, message)
            while len(self._events) > self.max_events:
                self._events.popitem(last=False)
        return event_id

    async def replay_events_after(self, last_event_id: EventId, send_callback: EventCallback) -> StreamId | None:
        with self._lock:
            if last_event_id not in self._events:
                return None
            stream_id = self._events[last_event_id][0]
            later = []
            seen = False
            for event_id, (sid, message) in self._events.items():
                if seen and sid == stream_id and message is not None:
                    later.append(EventMessage(message, event_id))
                seen = seen or event_id == last_event_id
        for event in later:
            await send_callback(event)
        return stream_id

    def size(self) -> int:  # not __len__: the SDK tests the store for truth ("is there one?")
        with self._lock:
            return len(self._events)
