"""`roboharness bench fuzz`: schemathesis against the running HTTP app, every response counted.

The server runs in its own process (``python -m lab.bench.fuzz PORT DIR STATS``) over a registry whose
only suite is the kinematic fake one, so no request a fuzzer sends can build a LIBERO scene. Around the
HTTP app sits a counting ASGI wrapper: every response's status, the 5xx, and every error body (status
>= 400, outside /mcp, whose errors are JSON-RPC) that is not the documented envelope
``{"error": {code, message, field?, details?}}``. The schemathesis CLI runs every check but
positive_data_acceptance (the server refuses some schema-valid requests on purpose: an unknown session,
pick-and-place without a target). The full run repeats schemathesis with seeds 1, 2, ... until the server
has counted at least TARGET_REQUESTS requests; the figures are the server's own counts, not an estimate.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

import httpx
import uvicorn

from lab.bench.server_procs import free_port, server_process
from lab.report import BenchReport
from server.http_app import create_app
from server.http_protocol import EnvelopeH11Protocol
from server.mcp_app import RoboHarnessMCP
from server.services import build_context, make_resources
from server.settings import Settings
from sim.fake import SUITE, FakeBackend
from sim.suites import SuiteRegistry
from tools.catalog import build_registry
from tools.resources import ResourceStore
from tools.sessions import SessionManager

CHECKS = ("not_a_server_error,status_code_conformance,content_type_conformance,response_headers_conformance,"
          "response_schema_conformance,negative_data_rejection,missing_required_header,unsupported_method,"
          "allow_header_conformance,use_after_free,ensure_resource_availability")
TARGET_REQUESTS = 50_000
ENVELOPE_KEYS = {"code", "message", "field", "details"}
MAX_EXAMPLES_KEPT = 20
# First calls of the semantic and memory tools load the text encoder (seconds): done before fuzzing so
# that schemathesis's request timeout never measures a model load.
WARM_UP = (("check_semantic_context", {"instruction": "warm up"}), ("retrieve_memory", {"instruction": "warm up"}))


def fake_only_settings(tmp: Path, **overrides: Any) -> Settings:
    """Settings of the evaluator's harness (the goal tool is served too: a fuzzer reaches every tool)."""
    return Settings(**{"fake_sim": True, "resources_dir": tmp / "resources", "max_sessions": 2, "busy_wait_s": 10.0,
                       "evaluation": True, **overrides})


def fake_only_mcp(settings: Settings, prompts_dir: Path | None = None) -> RoboHarnessMCP:
    """A server whose only suite is the kinematic fake one: whatever a fuzzer or a soak sends, no call can
    build a LIBERO scene (start_session and every validation spec resolve through this registry)."""

    def sessions() -> SessionManager:
        mgr = SessionManager(settings.max_sessions, settings.idle_timeout_s, busy_wait_s=settings.busy_wait_s,
                             suites=SuiteRegistry())
        mgr.register_backend(SUITE, FakeBackend())
        return mgr

    def resources() -> ResourceStore:
        store = make_resources(settings)
        if prompts_dir is not None:
            store.prompts_dir = prompts_dir
        return store

    return RoboHarnessMCP(build_registry(evaluation=settings.evaluation),
                          build_context(settings, {"sessions": sessions, "resources": resources}))


def is_envelope(body: bytes) -> bool:
    try:
        doc = json.loads(body)
    except ValueError:
        return False
    if not isinstance(doc, dict) or set(doc) != {"error"} or not isinstance(doc["error"], dict):
        return False
    err = doc["error"]
    return ({"code", "message"} <= set(err) <= ENVELOPE_KEYS and isinstance(err["code"], str)
            and isinstance(err["message"], str))


class CountingApp:
    """ASGI wrapper counting every HTTP response of ``inner``; keeps the first bad answers to reproduce."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self._lock = threading.Lock()
        self.requests = 0
        self.status: Counter[int] = Counter()
        self.server_errors = 0
        self.not_envelope = 0
        self.examples: list[dict[str, Any]] = []

    def snapshot(self) -> dict[str, Any]:
        with self._lock:
            return {"requests": self.requests, "status": {str(k): v for k, v in sorted(self.status.items())},
                    "server_errors": self.server_errors, "not_envelope": self.not_envelope,
                    "examples": list(self.examples)}

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.inner(scope, receive, send)
            return
        request = bytearray()
        state: dict[str, Any] = {"status": 0, "body": bytearray()}

        async def recv() -> Any:
            message = await receive()
            if message["type"] == "http.request" and len(request) < 2000:
                request.extend(message.get("body", b"")[:2000 - len(request)])
            return message

        async def watch(message: dict[str, Any]) -> None:
            if message["type"] == "http.response.start":
                state["status"] = message["status"]
            elif message["type"] == "http.response.body" and state["status"] >= 400:
                state["body"].extend(message.get("body", b""))
            await send(message)

        try:
            await self.inner(scope, recv, watch)
        finally:
            self._count(scope, bytes(request), state["status"], bytes(state["body"]))

    def _count(self, scope: dict[str, Any], request: bytes, status: int, body: bytes) -> None:
        bad_server = status >= 500 or status == 0  # 0: the app raised before answering
        bad_shape = status >= 400 and not scope["path"].startswith("/mcp") and not is_envelope(body)
        with self._lock:
            self.requests += 1
            self.status[status] += 1
            self.server_errors += bad_server
            self.not_envelope += bad_shape
            if (bad_server or bad_shape) and len(self.examples) < MAX_EXAMPLES_KEPT:
                self.examples.append({"method": scope["method"], "path": scope["path"],
                                      "query": scope.get("query_string", b"").decode("latin-1"),
                                      "request": request.decode("latin-1"), "status": status,
                                      "body": body[:500].decode("latin-1")})


def serve(port: int, tmp: Path, stats_path: Path) -> None:
    """The counting server until SIGTERM/SIGINT; the counts go to ``stats_path`` at exit."""
    tmp.mkdir(parents=True, exist_ok=True)
    settings = fake_only_settings(tmp, max_sessions=4, busy_wait_s=0.5)
    app = CountingApp(create_app(fake_only_mcp(settings), settings))
    config = uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", access_log=False, lifespan="on",
                            http=EnvelopeH11Protocol)

    def write(*_: Any) -> None:
        # write then rename: a reader never sees half a file
        part = stats_path.with_suffix(".part")
        part.write_text(json.dumps(app.snapshot(), indent=1))
        part.replace(stats_path)

    class Server(uvicorn.Server):
        # uvicorn re-raises SIGTERM/SIGINT once it has shut down, so code after run() never runs then
        def handle_exit(self, sig: int, frame: Any) -> None:
            write()
            super().handle_exit(sig, frame)

    signal.signal(signal.SIGUSR1, write)
    Server(config).run()
    write()


def _schemathesis(base: str, seed: int, max_examples: int, max_time: int, cwd: Path) -> dict[str, Any]:
    exe = Path(sys.executable).parent / "schemathesis"
    cmd = [str(exe), "run", f"{base}/openapi.json", "--checks", CHECKS, "--max-examples", str(max_examples),
           "--max-time", str(max_time), "--seed", str(seed), "--workers", "2", "--request-timeout", "60",
           "--no-color"]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=max_time + 600, cwd=cwd,
                          env={**os.environ, "SCHEMATHESIS_HOOKS": ""})
    out = proc.stdout
    summary = out[out.find("SUMMARY"):] if "SUMMARY" in out else out[-3000:]
    cases = re.search(r"(\d+) generated, (\d+) passed", summary)
    failed = re.search(r"(\d+) failed", summary.split("Test cases:")[-1]) if "Test cases:" in summary else None
    return {"seed": seed, "rc": proc.returncode, "seconds": round(time.monotonic() - t0, 1),
            "cases": int(cases.group(1)) if cases else None, "failed_cases": int(failed.group(1)) if failed else 0,
            "summary": summary[-1500:] if proc.returncode else ""}


def _counted(stats_path: Path, pid: int) -> int:
    """The server's request count now: SIGUSR1 makes it write its counts (waited for at most 10 s)."""
    stats_path.unlink(missing_ok=True)
    os.kill(pid, signal.SIGUSR1)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            return int(json.loads(stats_path.read_text())["requests"])
        except (OSError, ValueError):
            time.sleep(0.1)
    raise RuntimeError("the fuzz server did not report its counts within 10 s")


def run(quick: bool = False) -> BenchReport:
    # quick: one pass of at most 20 s (about a minute with the server's start and warm-up); full: passes
    # of at most 5 min until the target is counted (or 50 min of fuzzing spent: schemathesis generates
    # about 23 requests/s on one core here, so the target takes about 37 min). The clock starts after the
    # warm-up, which loads the text encoder.
    max_examples, pass_time, budget = (3, 20, 30) if quick else (300, 300, 50 * 60)
    tmp = Path(tempfile.mkdtemp(prefix="rh-fuzz-"))
    port = free_port()
    stats_path = tmp / "stats.json"
    env = {**os.environ, "ROBOHARNESS_HOME": str(tmp / "home"), "PYTHONHASHSEED": "0"}
    args = [sys.executable, "-m", "lab.bench.fuzz", str(port), str(tmp / "server"), str(stats_path)]
    base = f"http://127.0.0.1:{port}"
    passes: list[dict[str, Any]] = []
    t_start = time.monotonic()
    with server_process(args, env, port) as (_, pid):
        with httpx.Client(base_url=base, timeout=300) as http:
            for name, body in WARM_UP:
                http.post(f"/tools/{name}", json=body)
        warm_s = time.monotonic() - t_start
        t0 = time.monotonic()
        seed = 1
        while True:
            left = int(budget - (time.monotonic() - t0))
            if left < 10:
                break
            passes.append(_schemathesis(base, seed, max_examples, min(pass_time, left), tmp))
            seed += 1
            if quick or _counted(stats_path, pid) >= TARGET_REQUESTS:
                break
        seconds = time.monotonic() - t0
    stats = json.loads(stats_path.read_text())
    ours = len(WARM_UP)  # the bench's own warm-up calls are not the fuzzer's
    fuzz_requests = int(stats["requests"]) - ours
    figures = {"requests": fuzz_requests, "target_requests": None if quick else TARGET_REQUESTS,
               "status": stats["status"], "server_errors": stats["server_errors"],
               "not_envelope": stats["not_envelope"], "examples": stats["examples"],
               "schemathesis_passes": len(passes), "schemathesis_cases": sum(p["cases"] or 0 for p in passes),
               "schemathesis_failed_cases": sum(p["failed_cases"] for p in passes),
               "schemathesis_nonzero_exits": sum(p["rc"] != 0 for p in passes),
               "max_examples": max_examples, "checks": CHECKS, "seconds": round(seconds, 1),
               "warm_up_seconds": round(warm_s, 1),
               "requests_per_s": round(fuzz_requests / seconds, 1), "passes": passes}
    rows = [{"seed": p["seed"], "schemathesis rc": p["rc"], "cases": p["cases"], "failed": p["failed_cases"],
             "seconds": p["seconds"]} for p in passes]
    rows.append({"seed": "all", "schemathesis rc": figures["schemathesis_nonzero_exits"],
                 "cases": figures["schemathesis_cases"], "failed": figures["schemathesis_failed_cases"],
                 "seconds": figures["seconds"], "requests": fuzz_requests, "5xx": stats["server_errors"],
                 "not envelope": stats["not_envelope"],
                 "statuses": " ".join(f"{k}:{v}" for k, v in stats["status"].items())})
    notes = [f"fake-only suite registry; schemathesis --checks (all but positive_data_acceptance) --max-examples "
             f"{max_examples} --workers 2, seeds 1..{len(passes)}; requests are the server's own count "
             f"(minus {ours} warm-up calls of the bench)"]
    return BenchReport("fuzz", figures, rows, notes)


if __name__ == "__main__":
    serve(int(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3]))
