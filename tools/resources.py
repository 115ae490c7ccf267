"""The resource store: large payloads (frames, videos, trajectories) and documents (policy cards,
agent prompts) addressed by ``roboharness://`` URIs, so tool results carry a link and a small preview
instead of megabytes of base64.

    roboharness://sessions/{id}/frames/{n}.png       image/png         a camera frame
    roboharness://sessions/{id}/video.mp4            video/mp4         an episode recording
    roboharness://sessions/{id}/trajectories/{name}.json  application/json
    roboharness://sessions/{id}/status               application/json  live status (subscribable)
    roboharness://cards/{policy}                     text/markdown     policy_cards/{policy}.md
    roboharness://prompts/{name}                     text/markdown     agent_prompts/{name}.md

Stored items live on disk under ``data_home()/resources`` (they survive a server restart and can be
opened by a person) with a small in-memory cache of recent bytes. Dynamic items (session status) are
computed on read by a provider the composition root registers.
"""

from __future__ import annotations

import io
import json
import mimetypes
import re
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, Field

from core.errors import InvalidInput, UnknownResource
from core.paths import AGENT_PROMPTS_DIR, POLICY_CARDS_DIR, data_home, validate_name
from tools.context import ANYONE

SCHEME = "roboharness://"
TEXT_MIMES = ("text/markdown", "text/plain", "application/json")
# Every type a resource is served as: the HTTP API documents exactly these for GET /resources, so the
# store keeps to them (bytes of any other type are served as application/octet-stream).
MIME_TYPES = (*TEXT_MIMES, "image/png", "video/mp4", "application/octet-stream")


class ResourceRef(BaseModel):
    """A link to a stored resource; read it with MCP resources/read or GET /resources?uri=…"""

    uri: str = Field(description="roboharness:// URI of the resource; read it with resources/read")
    mime_type: str = Field(description="MIME type of the content, e.g. image/png, video/mp4, application/json")
    name: str = Field(description="short human-readable name")
    size_bytes: int = Field(ge=0, description="size of the content in bytes")
    description: str = Field(default="", description="what the resource holds")


@dataclass(frozen=True)
class _Entry:
    ref: ResourceRef
    path: Path


def frame_uri(session_id: str, n: int) -> str:
    return f"{SCHEME}sessions/{session_id}/frames/{n}.png"


STATUS_PATTERN = r"roboharness://sessions/([A-Za-z0-9][A-Za-z0-9_.-]{0,127})/status"
SESSION_PATTERN = re.compile(r"roboharness://sessions/([^/]+)/")


def session_of(uri: str) -> str | None:
    """The session a session-scoped URI belongs to (frames, video, trajectories, status), else None."""
    match = SESSION_PATTERN.match(uri)
    return match.group(1) if match else None


def status_uri(session_id: str) -> str:
    return f"{SCHEME}sessions/{session_id}/status"


def encode_png(image: NDArray[np.uint8]) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8)).save(buf, format="PNG", optimize=False)
    return buf.getvalue()


def thumbnail_png(image: NDArray[np.uint8], size: int = 32) -> bytes:
    """A tiny preview (a few hundred bytes to ~3 KB) small enough to sit inside a tool result."""
    from PIL import Image

    im = Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8))
    im.thumbnail((size, size))
    buf = io.BytesIO()
    im.save(buf, format="PNG")
    return buf.getvalue()


class ResourceStore:
    def __init__(self, root: Path, *, cards_dir: Path = POLICY_CARDS_DIR, prompts_dir: Path = AGENT_PROMPTS_DIR,
                 cache_bytes: int = 32 * 1024 * 1024):
        self.root = root
        self.cards_dir = cards_dir
        self.prompts_dir = prompts_dir
        self._entries: dict[str, _Entry] = {}
        self._cache: OrderedDict[str, bytes] = OrderedDict()
        self._cache_limit = cache_bytes
        self._cache_size = 0
        self._lock = threading.Lock()
        self._providers: list[tuple[re.Pattern[str], Callable[[re.Match[str]], Any], str,
                                   Callable[[str], list[ResourceRef]] | None]] = []
        self._listeners: list[Callable[[str], None]] = []
        self._visible: Callable[[str, str], bool] = lambda principal, uri: True

    # -- writing ----------------------------------------------------------------------------------
    def put(self, relative: str, data: bytes, mime_type: str | None = None, description: str = "") -> ResourceRef:
        """Store bytes under ``roboharness://{relative}`` (segments validated: no traversal)."""
        parts = relative.split("/")
        for p in parts:
            validate_name(p, "resource path segment")
        uri = SCHEME + relative
        mime = mime_type or mimetypes.guess_type(parts[-1])[0] or "application/octet-stream"
        if mime not in MIME_TYPES:
            mime = "application/octet-stream"
        path = self.root.joinpath(*parts)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_bytes(data)
        tmp.replace(path)
        ref = ResourceRef(uri=uri, mime_type=mime, name=parts[-1], size_bytes=len(data), description=description)
        with self._lock:
            self._entries[uri] = _Entry(ref, path)
            self._remember(uri, data)
        self.notify_changed(uri)
        return ref

    def put_frame(self, session_id: str, n: int, image: NDArray[np.uint8], camera: str) -> ResourceRef:
        validate_name(session_id, "session_id")
        return self.put(f"sessions/{session_id}/frames/{n}.png", encode_png(image), "image/png",
                        f"{camera} camera frame {n} of session {session_id} ({image.shape[1]}x{image.shape[0]})")

    def put_json(self, relative: str, payload: Any, description: str = "") -> ResourceRef:
        return self.put(relative, json.dumps(payload, default=_json_default).encode(), "application/json", description)

    def put_file(self, relative: str, source: Path, mime_type: str | None = None, description: str = "") -> ResourceRef:
        return self.put(relative, Path(source).read_bytes(), mime_type, description)

    def _remember(self, uri: str, data: bytes) -> None:
        if len(data) > self._cache_limit // 4:
            return
        old = self._cache.pop(uri, None)
        if old is not None:
            self._cache_size -= len(old)
        self._cache[uri] = data
        self._cache_size += len(data)
        while self._cache_size > self._cache_limit:
            _, dropped = self._cache.popitem(last=False)
            self._cache_size -= len(dropped)

    def drop_session(self, session_id: str) -> int:
        """Forget a session's stored items from the index (files stay on disk as a record)."""
        prefix = f"{SCHEME}sessions/{session_id}/"
        with self._lock:
            gone = [u for u in self._entries if u.startswith(prefix)]
            for u in gone:
                del self._entries[u]
                data = self._cache.pop(u, None)
                if data is not None:
                    self._cache_size -= len(data)
        return len(gone)

    # -- dynamic resources and change notification --------------------------------------------------
    def provide(self, pattern: str, reader: Callable[[re.Match[str]], Any], mime_type: str = "application/json",
                listing: Callable[[str], list[ResourceRef]] | None = None) -> None:
        """Serve URIs matching the regex ``pattern`` by calling ``reader(match)`` (a JSON-able value or
        bytes); ``listing(principal)`` names the URIs that exist now for that client, for resources/list."""
        self._providers.append((re.compile(pattern), reader, mime_type, listing))

    def restrict(self, visible: Callable[[str, str], bool]) -> None:
        """``visible(principal, uri)``: whether a client may see a URI (another client's session's frames
        and status are not there for it: not listed, not read, not suggested)."""
        self._visible = visible

    def on_change(self, listener: Callable[[str], None]) -> None:
        self._listeners.append(listener)

    def notify_changed(self, uri: str) -> None:
        for listener in list(self._listeners):
            listener(uri)

    # -- reading ----------------------------------------------------------------------------------
    def read(self, uri: str, principal: str = ANYONE) -> tuple[bytes | str, str]:
        """(content, mime type): text for text types, bytes otherwise. UnknownResource lists near URIs
        (those ``principal`` may see)."""
        if not uri.startswith(SCHEME):
            raise InvalidInput(f"resource URIs start with {SCHEME!r}; got {uri!r}", field="uri")
        if principal != ANYONE and not self._visible(principal, uri):
            raise UnknownResource(uri, [r.uri for r in self.list(principal)], field="uri")
        rest = uri[len(SCHEME):]
        kind, _, name = rest.partition("/")
        if kind in ("cards", "prompts") and "/" not in name:
            docs = self.cards() if kind == "cards" else self.prompts()
            if name not in docs:
                raise UnknownResource(uri, [f"{SCHEME}{kind}/{n}" for n in docs], field="uri")
            return docs[name].read_text(encoding="utf-8"), "text/markdown"
        for pattern, reader, mime, _ in self._providers:
            match = pattern.fullmatch(uri)
            if match:
                value = reader(match)
                if isinstance(value, bytes):
                    return value, mime
                return json.dumps(value, default=_json_default), mime
        with self._lock:
            entry = self._entries.get(uri)
            data = self._cache.get(uri)
        if entry is None:
            raise UnknownResource(uri, [r.uri for r in self.list(principal)], field="uri")
        if data is None:
            data = entry.path.read_bytes()
        if entry.ref.mime_type in TEXT_MIMES:
            return data.decode("utf-8"), entry.ref.mime_type
        return data, entry.ref.mime_type

    def _documents(self, folder: Path) -> dict[str, Path]:
        if not folder.is_dir():
            return {}
        return {p.stem: p for p in sorted(folder.glob("*.md")) if not p.name.startswith((".", "_"))}

    def cards(self) -> dict[str, Path]:
        """Shipped cards, each replaced by its evolved version where metadata evolution revised it."""
        docs = self._documents(self.cards_dir)
        if self.cards_dir == POLICY_CARDS_DIR:  # the default library: evolution writes beside the data
            docs.update(self._documents(data_home() / "cards"))
        return docs

    def prompts(self) -> dict[str, Path]:
        return self._documents(self.prompts_dir)

    def list(self, principal: str = ANYONE) -> list[ResourceRef]:
        out: list[ResourceRef] = []
        for kind, docs in (("cards", self.cards()), ("prompts", self.prompts())):
            what = "policy card" if kind == "cards" else "agent prompt"
            for name, path in docs.items():
                out.append(ResourceRef(uri=f"{SCHEME}{kind}/{name}", mime_type="text/markdown", name=name,
                                       size_bytes=path.stat().st_size, description=f"{what} {name}"))
        for _, _, _, listing in self._providers:
            if listing is not None:
                out.extend(listing(principal))
        with self._lock:
            out.extend(e.ref for e in self._entries.values())
        if principal == ANYONE:
            return out
        return [r for r in out if self._visible(principal, r.uri)]


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot serialise {type(value).__name__}")
