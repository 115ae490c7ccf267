"""Independent MCP clients (TypeScript, not written here) against RoboHarness: the MCP Inspector CLI over
stdio and HTTP, and the MCP conformance suite over streamable HTTP with a fixture-only baseline.

They are installed by scripts/setup_node.sh into .node/; without it these tests skip, saying so.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import pytest

from server.http_app import create_app
from tests.server.helpers import ROOT, build_test_mcp, child_env, fake_settings, live_uvicorn, roboharness_exe

NODE_BIN = ROOT / ".node" / "node_modules" / ".bin"
BASELINE = Path(__file__).parent / "conformance-baseline.yml"
GENERIC = ("server-initialize", "ping", "tools-list", "resources-list", "prompts-list", "logging-set-level",
           "completion-complete", "resources-subscribe", "resources-unsubscribe", "server-sse-multiple-streams",
           "dns-rebinding-protection", "tools-call-error")

pytestmark = [
    pytest.mark.node,
    pytest.mark.skipif(
        not (NODE_BIN / "node").exists(), reason="Node clients not installed: run scripts/setup_node.sh"
    ),
]


def _env(tmp: Path) -> dict[str, str]:
    env = child_env(tmp)
    env["PATH"] = f"{NODE_BIN}{os.pathsep}{env.get('PATH', '')}"  # Node 22 from .node, not the system's
    env["MCP_CATALOG_PATH"] = str(tmp / "inspector-catalog.json")
    return env


def _inspector(tmp: Path, *args: str, rc: int = 0) -> dict:
    proc = subprocess.run([str(NODE_BIN / "inspector"), "--cli", *args], env=_env(tmp), cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == rc, proc.stderr[-2000:]  # the CLI exits 5 for a tool's isError result
    return json.loads(proc.stdout)


@pytest.fixture(scope="module")
def url(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("node-http")
    with live_uvicorn(create_app(build_test_mcp(tmp), fake_settings(tmp))) as base:
        yield f"{base}/mcp"


def test_inspector_lists_and_calls_tools_over_stdio(tmp_path):
    # The Inspector gives a spawned server only the variables passed with -e.
    server = ["-e", "ROBOHARNESS_FAKE_SIM=1", "-e", f"ROBOHARNESS_HOME={tmp_path / 'home'}", "-e", "MUJOCO_GL=egl",
              roboharness_exe(), "serve", "--stdio"]
    tools = _inspector(tmp_path, "--method", "tools/list", *server)
    assert {"start_session", "get_observation", "end_session"} <= {t["name"] for t in tools["tools"]}
    # --tool-arg takes every following word, so it goes last.
    listed = _inspector(tmp_path, "--method", "tools/call", "--tool-name", "list_tasks", *server,
                        "--tool-arg", "suite=fake")
    assert listed["structuredContent"]["total"] == 2
    bad = _inspector(tmp_path, "--method", "tools/call", "--tool-name", "get_observation", *server,
                     "--tool-arg", "session_id=nope", rc=5)
    assert bad["isError"] is True and "unknown session" in bad["content"][0]["text"]


def test_inspector_lists_and_calls_tools_over_http(url, tmp_path):
    tools = _inspector(tmp_path, url, "--method", "tools/list")
    assert "hold_position" in {t["name"] for t in tools["tools"]}
    started = _inspector(tmp_path, url, "--method", "tools/call", "--tool-name", "start_session",
                         "--tool-arg", "suite=fake", "task=lift_the_cube")
    sid = started["structuredContent"]["session_id"]
    status = _inspector(tmp_path, url, "--method", "tools/call", "--tool-name", "get_goal_status",
                        "--tool-arg", f"session_id={sid}")
    assert status["structuredContent"]["success"] is False
    card = _inspector(tmp_path, url, "--method", "resources/read", "--uri", f"roboharness://sessions/{sid}/status")
    assert json.loads(card["contents"][0]["text"])["task"] == "lift_the_cube"


def test_conformance_suite_passes_every_generic_scenario(url, tmp_path):
    proc = subprocess.run([str(NODE_BIN / "conformance"), "server", "--url", url, "--expected-failures",
                           str(BASELINE), "-o", str(tmp_path / "results")], env=_env(tmp_path), cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    out = proc.stdout + proc.stderr
    summary = dict(re.findall(r"^[✓✗] ([\w-]+): (\d+ passed, \d+ failed)", out, re.M))
    for scenario in GENERIC:
        assert summary.get(scenario, "").endswith(" 0 failed"), (scenario, summary.get(scenario), out[-3000:])
    baseline = set(re.findall(r"^\s+- ([\w-]+)", BASELINE.read_text(), re.M))
    failed = {s for s, v in summary.items() if not v.endswith(" 0 failed")}
    assert failed <= baseline, f"unexpected failures: {sorted(failed - baseline)}"
    assert proc.returncode == 0, out[-3000:]  # also fails on a stale baseline entry that now passes
    assert re.search(r"^Total: \d+ passed, \d+ failed", out, re.M)
