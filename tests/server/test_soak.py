"""A bounded soak over the HTTP API on the fake sim: 20 sessions created, stepped (half of them as
background jobs) and ended, and 2,000 light calls; resident memory must not keep growing, and the
server leaves no thread and no open file behind once it stops."""

from __future__ import annotations

import gc
import json
import os
import threading
import time
from pathlib import Path

import httpx

from server.http_app import create_app
from tests.server.helpers import fake_only_mcp, fake_settings, live_uvicorn

SESSIONS, LIGHT_CALLS = 20, 2000
RSS_GROWTH_LIMIT_MB = 40.0


def _rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS in /proc/self/status")


def _open_files() -> int:
    return len(os.listdir("/proc/self/fd"))


def _episode(http: httpx.Client, k: int) -> None:
    started = http.post("/tools/start_session", json={"suite": "fake", "task": k % 2, "seed": k})
    assert started.status_code == 200, started.text
    sid = started.json()["session_id"]
    hold = {"session_id": sid, "steps": 20}
    if k % 2:  # as a job: polled to its end
        job = http.post("/tools/hold_position", json=hold, headers={"prefer": "respond-async"})
        assert job.status_code == 202, job.text
        deadline = time.monotonic() + 30
        while (state := http.get(job.headers["location"]).json())["status"] == "working":
            assert time.monotonic() < deadline, state
            time.sleep(state["poll_interval_ms"] / 1000)
        assert state["status"] == "completed" and state["result"]["steps_taken"] == 20, state
    else:
        assert http.post("/tools/hold_position", json=hold).json()["steps_taken"] == 20
    obs = http.post("/tools/get_observation", json={"session_id": sid, "cameras": ["agentview"], "image_size": 32})
    assert obs.status_code == 200 and obs.json()["images"], obs.text
    assert http.post("/tools/end_session", json={"session_id": sid}).status_code == 200


def _light(http: httpx.Client, i: int, sid: str) -> None:
    calls = (("POST", "/tools/list_suites", None), ("POST", "/tools/list_tasks", {"suite": "fake"}),
             ("POST", "/tools/get_goal_status", {"session_id": sid}), ("GET", "/health", None),
             ("POST", "/tools/get_goal_status", {"session_id": "no-such-session"}))
    method, path, body = calls[i % len(calls)]
    r = http.request(method, path, json=body)
    assert r.status_code in (200, 404) and r.status_code < 500, r.text
    if path.endswith("get_goal_status") and body and body["session_id"] == "no-such-session":
        assert r.json()["error"]["code"] == "not_found"


def test_sessions_and_light_calls_leave_memory_threads_and_files_as_they_were(tmp_path, capsys):
    threads_before = {t.ident for t in threading.enumerate()}
    files_before = _open_files()
    mcp = fake_only_mcp(tmp_path, max_sessions=4)
    figures: dict[str, float] = {}
    with live_uvicorn(create_app(mcp, fake_settings(tmp_path, max_sessions=4))) as url:
        with httpx.Client(base_url=url, timeout=60) as http:
            keeper = http.post("/tools/start_session", json={"suite": "fake", "task": 0}).json()["session_id"]
            for k in range(2):  # warm-up: imports, caches and pools reach their working size
                _episode(http, k)
            for i in range(200):
                _light(http, i, keeper)
            gc.collect()
            figures["rss_start_mb"] = _rss_mb()
            t0 = time.perf_counter()
            for k in range(SESSIONS):
                _episode(http, k)
                for i in range(LIGHT_CALLS // SESSIONS):
                    _light(http, i, keeper)
            figures["soak_s"] = time.perf_counter() - t0
            gc.collect()
            figures["rss_end_mb"] = _rss_mb()
            figures["threads_serving"] = threading.active_count()
            assert http.post("/tools/end_session", json={"session_id": keeper}).status_code == 200
        assert len(mcp.context.service("sessions")) == 0
    mcp.close()
    deadline = time.monotonic() + 30  # worker threads of the stopped loop wind down (bounded wait)
    while time.monotonic() < deadline:
        left = [t for t in threading.enumerate() if t.ident not in threads_before and t.is_alive()]
        if not left:
            break
        time.sleep(0.1)
    figures["rss_growth_mb"] = figures["rss_end_mb"] - figures["rss_start_mb"]
    figures["threads_left"] = len(left)
    figures["files_left"] = _open_files() - files_before
    with capsys.disabled():
        print("\nsoak figures:", json.dumps({k: round(v, 2) for k, v in figures.items()}))
    assert figures["rss_growth_mb"] < RSS_GROWTH_LIMIT_MB, figures
    assert left == [], [t.name for t in left]
    assert figures["files_left"] <= 0, figures
