"""The resource store: stored payloads by URI with mime types, documents from folders, no traversal."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.errors import InvalidInput, UnknownResource
from tools.resources import ResourceStore


@pytest.fixture
def store(tmp_path):
    cards, prompts = tmp_path / "cards", tmp_path / "prompts"
    cards.mkdir()
    prompts.mkdir()
    (cards / "tamp.md").write_text("---\nname: tamp\n---\n# TAMP\n")
    (prompts / "system_prompt.md").write_text("# System prompt\n")
    return ResourceStore(tmp_path / "res", cards_dir=cards, prompts_dir=prompts, cache_bytes=1024)


def test_frames_videos_and_trajectories_round_trip_with_mime_types(store, tmp_path):
    img = np.zeros((8, 8, 3), np.uint8)
    img[2:4, 2:4] = 255
    frame = store.put_frame("s1", 1, img, "agentview")
    data, mime = store.read(frame.uri)
    assert frame.uri == "roboharness://sessions/s1/frames/1.png" and mime == "image/png" and data[:4] == b"\x89PNG"
    video = tmp_path / "v.mp4"
    video.write_bytes(b"\x00\x00\x00\x18ftypmp42" + bytes(5000))  # bigger than the cache: read from disk
    ref = store.put_file("sessions/s1/video.mp4", video)
    assert ref.mime_type == "video/mp4" and store.read(ref.uri)[0] == video.read_bytes()
    traj = store.put_json("sessions/s1/trajectories/run1.json", {"states": np.arange(3)})
    text, mime = store.read(traj.uri)
    assert mime == "application/json" and json.loads(text) == {"states": [0, 1, 2]}
    assert {r.uri for r in store.list()} >= {frame.uri, ref.uri, traj.uri, "roboharness://cards/tamp",
                                           "roboharness://prompts/system_prompt"}


def test_documents_and_unknown_uris(store):
    assert store.read("roboharness://cards/tamp")[1] == "text/markdown"
    with pytest.raises(UnknownResource) as err:
        store.read("roboharness://cards/tmap")
    assert "roboharness://cards/tamp" in err.value.suggestions
    with pytest.raises(InvalidInput):
        store.read("file:///etc/passwd")


def test_paths_cannot_escape_the_store(store):
    for bad in ("sessions/../../etc/x", "sessions/.hidden/x", "/abs/x"):
        with pytest.raises(InvalidInput):
            store.put(bad, b"x")


def test_change_listeners_hear_about_new_items(store):
    seen = []
    store.on_change(seen.append)
    ref = store.put("sessions/s2/trajectories/a.json", b"{}")
    assert seen == [ref.uri]
