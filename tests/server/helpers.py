"""Shared helpers of the server tests: a server over the fake suite, a live uvicorn on loopback."""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import uvicorn

from lab.bench import fuzz as bench_fuzz
from server.http_app import create_app
from server.http_protocol import EnvelopeH11Protocol
from server.mcp_app import RoboHarnessMCP
from server.services import build_context, make_resources
from server.settings import Settings
from tools.catalog import build_registry
from tools.resources import ResourceStore

ROOT = Path(__file__).resolve().parents[2]
PROMPT = "# Tool-use guide\n\nCall list_suites first, then start_session.\n"


def fake_settings(tmp: Path, **overrides: Any) -> Settings:
    """The settings of a test server. These tests are the evaluator's harness: the goal tool is served."""
    return bench_fuzz.fake_only_settings(tmp, **overrides)


def prompt_dir(tmp: Path) -> Path:
    d = tmp / "prompts"
    d.mkdir(parents=True, exist_ok=True)
    (d / "tool_use_guide.md").write_text(PROMPT)
    return d


def build_test_mcp(tmp: Path, **overrides: Any) -> RoboHarnessMCP:
    """A server over the fake suite, with its own resources folder and one agent prompt."""
    settings = fake_settings(tmp, **overrides)
    prompts = prompt_dir(tmp)

    def resources() -> ResourceStore:
        store = make_resources(settings)
        store.prompts_dir = prompts
        return store

    return RoboHarnessMCP(
        build_registry(evaluation=settings.evaluation), build_context(settings, {"resources": resources})
    )


def fake_only_mcp(tmp: Path, **overrides: Any) -> RoboHarnessMCP:
    """A server whose only suite is the kinematic fake one (lab/bench/fuzz.py), with this test's prompt."""
    return bench_fuzz.fake_only_mcp(fake_settings(tmp, **overrides), prompt_dir(tmp))


def child_env(tmp: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROBOHARNESS_FAKE_SIM="1", ROBOHARNESS_HOME=str(tmp / "home"), ROBOHARNESS_MAX_SESSIONS="2",
               ROBOHARNESS_EVALUATION="1",
               MUJOCO_GL=env.get("MUJOCO_GL", "egl"), PYTHONHASHSEED="0")
    return env


def roboharness_exe() -> str:
    exe = Path(sys.executable).parent / "roboharness"
    return str(exe)


@contextmanager
def live_uvicorn(app: Any, host: str = "127.0.0.1") -> Iterator[str]:
    """Run ``app`` on a free loopback port in a thread; yields the base URL. Every wait is bounded."""
    config = uvicorn.Config(app, host=host, port=0, log_level="warning", access_log=False, lifespan="on",
                            http=EnvelopeH11Protocol)
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    started = threading.Event()
    for _ in range(400):  # up to 20 s
        if server.started:
            started.set()
            break
        if not thread.is_alive():
            break
        thread.join(0.05)
    if not started.is_set():
        server.should_exit = True
        raise RuntimeError("uvicorn did not start within 20 s")
    port = server.servers[0].sockets[0].getsockname()[1]
    try:
        yield f"http://{host}:{port}"
    finally:
        server.should_exit = True
        thread.join(15)


@contextmanager
def served(tmp: Path, **overrides: Any) -> Iterator[str]:
    """A server over the fake suite (build_test_mcp) behind the HTTP app on loopback; yields its URL."""
    with live_uvicorn(create_app(build_test_mcp(tmp, **overrides), fake_settings(tmp, **overrides))) as url:
        yield url
