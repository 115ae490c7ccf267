"""`roboharness bench server`: what the tool server adds to an MCP round trip.

A light RoboHarness tool (list_tasks on a cached suite; get_policy_card when the card tools are
registered) is timed in-process, over stdio and over streamable HTTP, against a bare `MCPServer` with
one trivial tool, in the same run and on the same transports (servers in their own processes for stdio
and HTTP). Then 8 concurrent HTTP clients × 200 calls: errors and latency percentiles.
Targets: ≤ 1.25x the bare server on every transport, p50 ≤ 3 ms over stdio, zero errors.
"""

from __future__ import annotations

import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import anyio
from mcp import Client, StdioServerParameters

from core.bench import BenchReport

ROOT = Path(__file__).resolve().parent.parent
LIGHT: tuple[str, dict[str, Any]] = ("list_tasks", {"suite": "libero_goal", "limit": 1})
CARD = "get_policy_card"


def bare_server() -> Any:
    from mcp.server.mcpserver import MCPServer

    bare = MCPServer("bare", log_level="WARNING")

    @bare.tool()
    def trivial(n: int = 0) -> int:
        """Return n."""
        return n

    return bare


def adapter_server() -> Any:
    """The bare server's trivial tool, but registered in a ToolRegistry and served by RoboHarnessMCP:
    isolates what the adapter adds from what a real tool's payload and schema cost."""
    from pydantic import BaseModel, Field

    from server.mcp_app import RoboHarnessMCP
    from server.services import build_context
    from server.settings import Settings
    from tools.registry import ToolRegistry, tool

    class TrivialInput(BaseModel):
        n: int = Field(default=0, description="a number")

    class TrivialResult(BaseModel):
        result: int = Field(description="the same number")

    @tool("trivial", "session", TrivialInput, TrivialResult, read_only=True)
    def trivial(inp: TrivialInput, ctx: Any) -> TrivialResult:
        """Return n."""
        return TrivialResult(result=inp.n)

    return RoboHarnessMCP(ToolRegistry([trivial]), build_context(Settings()))


def _pct(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


async def _one(client: Client, name: str, args: dict[str, Any]) -> float:
    t0 = time.perf_counter()
    r = await client.call_tool(name, args)
    dt = 1000 * (time.perf_counter() - t0)
    if r.is_error:
        raise RuntimeError(f"{name} failed: {getattr(r.content[0], 'text', r.content)}")
    return dt


def _measure(connect_ours: Callable[[], Any], connect_bare: Callable[[], Any], calls: list[tuple[str, dict[str, Any]]],
             n: int, warmup: int) -> tuple[dict[str, list[float]], list[float]]:
    """Both servers at once, calls interleaved (ours, bare, ours, …) so that the load of a shared
    machine falls on both alike; returns (ours by tool, bare)."""

    async def main() -> tuple[dict[str, list[float]], list[float]]:
        async with connect_ours() as ours, connect_bare() as bare:
            names = {t.name for t in (await ours.list_tools()).tools}
            todo = [(name, args) for name, args in calls if name in names]
            await bare.list_tools()
            out: dict[str, list[float]] = {name: [] for name, _ in todo}
            base: list[float] = []  # one bare call per ours call, index-aligned across tools in order
            for i in range(warmup + n):
                for name, args in todo:
                    if i % 2:  # alternate who goes first: the second call of a pair runs on a warmer loop
                        dt_bare = await _one(bare, "trivial", {"n": 1})
                        dt_ours = await _one(ours, name, args)
                    else:
                        dt_ours = await _one(ours, name, args)
                        dt_bare = await _one(bare, "trivial", {"n": 1})
                    if i >= warmup:
                        out[name].append(dt_ours)
                        base.append(dt_bare)
            return out, base

    return anyio.run(main)


def _children() -> set[int]:
    out: set[int] = set()
    for task in Path("/proc/self/task").iterdir():
        try:
            out |= {int(x) for x in (task / "children").read_text().split()}
        except OSError:
            pass
    return out


def _cpu_s(pid: int | None) -> float:
    """CPU seconds (user + system) of a process; 0 if it cannot be read."""
    if pid is None:
        return 0.0
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _cpu_per_call(connect: Callable[[], Any], name: str, args: dict[str, Any], n: int, warmup: int,
                  server_pid: int | None = None) -> float:
    """CPU milliseconds per round trip, client and server process together: unlike wall time, this
    hardly depends on what else the machine is running."""

    async def main() -> float:
        before = _children()
        async with connect() as client:
            pid = server_pid
            if pid is None:
                new = _children() - before
                pid = min(new) if new else None  # a spawned stdio server
            for _ in range(warmup):
                await _one(client, name, args)
            c0, s0 = time.process_time(), _cpu_s(pid)
            for _ in range(n):
                await _one(client, name, args)
            return 1000 * ((time.process_time() - c0) + (_cpu_s(pid) - s0)) / n

    return anyio.run(main)


def _env(home: str) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROBOHARNESS_HOME=home, MUJOCO_GL=env.get("MUJOCO_GL", "egl"), PYTHONHASHSEED="0",
               ROBOHARNESS_LOG_LEVEL="WARNING")
    return env


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def _process(args: list[str], env: dict[str, str], port: int) -> Iterator[tuple[str, int]]:
    proc = subprocess.Popen(args, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                raise RuntimeError(f"server exited: {proc.stderr.read().decode()[-2000:] if proc.stderr else ''}")
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                    break
            except OSError:
                time.sleep(0.1)
        else:
            raise RuntimeError("server did not listen within 60 s")
        yield f"http://127.0.0.1:{port}/mcp", proc.pid
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def _ours_exe() -> list[str]:
    return [str(Path(sys.executable).parent / "roboharness")]


def _concurrent(url: str, clients: int, calls: int) -> dict[str, Any]:
    name, args = LIGHT
    latencies: list[float] = []
    errors = 0

    async def worker() -> None:
        nonlocal errors
        async with Client(url) as client:
            await client.call_tool(name, args)
            for _ in range(calls):
                t0 = time.perf_counter()
                try:
                    r = await client.call_tool(name, args)
                    errors += int(r.is_error)
                except Exception:  # noqa: BLE001 - counted, this is what the figure is about
                    errors += 1
                latencies.append(1000 * (time.perf_counter() - t0))

    async def main() -> float:
        t0 = time.perf_counter()
        async with anyio.create_task_group() as tg:
            for _ in range(clients):
                tg.start_soon(worker)
        return time.perf_counter() - t0

    wall = anyio.run(main)
    return {"clients": clients, "calls_per_client": calls, "errors": errors, "p50_ms": _pct(latencies, 0.5),
            "p95_ms": _pct(latencies, 0.95), "throughput_calls_s": len(latencies) / wall}


def run(quick: bool = False) -> BenchReport:
    from server.main import build_mcp
    from server.settings import Settings

    n, warmup = (100, 20) if quick else (500, 50)
    per_client = 50 if quick else 200
    rows: list[dict[str, Any]] = []
    figures: dict[str, Any] = {}
    home = tempfile.mkdtemp(prefix="rh-bench-")
    os.environ.setdefault("ROBOHARNESS_HOME", home)
    ours_calls: list[tuple[str, dict[str, Any]]] = [LIGHT, (CARD, {"name": "tamp"})]

    def record(transport: str, ours: dict[str, list[float]], b: list[float]) -> None:
        rows.append({"transport": transport, "tool": "bare trivial", "p50_ms": statistics.median(b),
                     "p95_ms": _pct(b, 0.95), "ratio_p50": 1.0, "paired_ratio_p50": 1.0})
        k = len(ours)
        for j, (tool_name, t) in enumerate(ours.items()):
            pair = b[j::k]  # the bare call timed right next to each of this tool's calls
            ratio = statistics.median(t) / statistics.median(pair)
            paired = statistics.median([x / y for x, y in zip(t, pair, strict=True)])
            rows.append({"transport": transport, "tool": tool_name, "p50_ms": statistics.median(t),
                         "p95_ms": _pct(t, 0.95), "ratio_p50": ratio, "paired_ratio_p50": paired})
            figures[f"{transport}.{tool_name}.p50_ms"] = statistics.median(t)
            figures[f"{transport}.{tool_name}.ratio"] = ratio
            figures[f"{transport}.{tool_name}.paired_ratio"] = paired
        figures[f"{transport}.bare.p50_ms"] = statistics.median(b)

    def adapter(transport: str, adapter_c: Callable[[], Any], bare_c: Callable[[], Any]) -> None:
        out, base = _measure(adapter_c, bare_c, [("trivial", {"n": 1})], n, warmup)
        t = out["trivial"]
        ratio = statistics.median(t) / statistics.median(base)
        figures[f"{transport}.adapter_trivial.ratio"] = ratio
        rows.append({"transport": transport, "tool": "trivial via RoboHarness adapter", "p50_ms": statistics.median(t),
                     "p95_ms": _pct(t, 0.95), "ratio_p50": ratio,
                     "paired_ratio_p50": statistics.median([x / y for x, y in zip(t, base, strict=True)])})

    def cpu(transport: str, ours_c: Callable[[], Any], bare_c: Callable[[], Any], pid_o: int | None,
            pid_b: int | None) -> None:
        # In-process the server is this process: count its CPU once (server pid = own pid adds nothing new).
        same = pid_o == os.getpid()
        o = _cpu_per_call(ours_c, LIGHT[0], LIGHT[1], n, warmup, -1 if same else pid_o)
        b = _cpu_per_call(bare_c, "trivial", {"n": 1}, n, warmup, -1 if same else pid_b)
        figures[f"{transport}.{LIGHT[0]}.cpu_ms_per_call"] = o
        figures[f"{transport}.bare.cpu_ms_per_call"] = b
        figures[f"{transport}.{LIGHT[0]}.cpu_ratio"] = o / b
        rows.append({"transport": transport, "tool": "bare trivial, CPU ms per call", "p50_ms": b, "p95_ms": "",
                     "ratio_p50": 1.0, "paired_ratio_p50": ""})
        rows.append({"transport": transport, "tool": f"{LIGHT[0]}, CPU ms per call", "p50_ms": o, "p95_ms": "",
                     "ratio_p50": o / b, "paired_ratio_p50": ""})

    # in-process
    ours_server = build_mcp(Settings(resources_dir=Path(home) / "resources"))
    try:
        record("in-process", *_measure(lambda: Client(ours_server), lambda: Client(bare_server()), ours_calls, n,
                                       warmup))
        cpu("in-process", lambda: Client(ours_server), lambda: Client(bare_server()), os.getpid(), os.getpid())
        adapter("in-process", lambda: Client(adapter_server()), lambda: Client(bare_server()))
    finally:
        ours_server.context.service("sessions").close_all()

    # stdio
    env = _env(home)
    ours_params = StdioServerParameters(command=_ours_exe()[0], args=["serve", "--stdio"], env=env, cwd=str(ROOT))
    bare_params = StdioServerParameters(command=sys.executable, args=["-m", "server.bench", "--bare", "stdio"],
                                        env=env, cwd=str(ROOT))
    record("stdio", *_measure(lambda: Client(ours_params), lambda: Client(bare_params), ours_calls, n, warmup))
    cpu("stdio", lambda: Client(ours_params), lambda: Client(bare_params), None, None)
    adapter_params = StdioServerParameters(command=sys.executable, args=["-m", "server.bench", "--adapter", "stdio"],
                                           env=env, cwd=str(ROOT))
    adapter("stdio", lambda: Client(adapter_params), lambda: Client(bare_params))

    # streamable HTTP (each server in its own process)
    p1, p2 = _free_port(), _free_port()
    with _process(_ours_exe() + ["serve", "--http", "--port", str(p1)], env, p1) as (url, pid1), \
            _process([sys.executable, "-m", "server.bench", "--bare", "http", str(p2)], env, p2) as (bare_url, pid2):
        record("http", *_measure(lambda: Client(url), lambda: Client(bare_url), ours_calls, n, warmup))
        cpu("http", lambda: Client(url), lambda: Client(bare_url), pid1, pid2)
        conc = _concurrent(url, 8, per_client)
    p3 = _free_port()
    with _process([sys.executable, "-m", "server.bench", "--adapter", "http", str(p3)], env, p3) as (a_url, _), \
            _process([sys.executable, "-m", "server.bench", "--bare", "http", str(p2)], env, p2) as (bare_url, _):
        adapter("http", lambda: Client(a_url), lambda: Client(bare_url))
    figures["http.concurrent"] = conc
    rows.append({"transport": "http, 8 clients", "tool": LIGHT[0], "p50_ms": conc["p50_ms"], "p95_ms": conc["p95_ms"],
                 "ratio_p50": "", "paired_ratio_p50": ""})

    # The target is about the light tool; the card row shows what a heavier handler costs on top.
    worst = max(v for k, v in figures.items() if k.endswith(f".{LIGHT[0]}.ratio"))
    figures["worst_ratio"] = worst
    worst_cpu = max(v for k, v in figures.items() if k.endswith(".cpu_ratio"))
    figures["worst_cpu_ratio"] = worst_cpu
    figures["targets"] = {"ratio_le_1.25": worst <= 1.25, "cpu_ratio_le_1.25": worst_cpu <= 1.25,
                          "stdio_p50_le_3ms": figures.get(f"stdio.{LIGHT[0]}.p50_ms", 1e9) <= 3.0,
                          "concurrent_zero_errors": conc["errors"] == 0}
    load = os.getloadavg()[0]
    figures["load_average_1min"] = load
    figures["worst_adapter_ratio"] = max(v for k, v in figures.items() if k.endswith(".adapter_trivial.ratio"))
    notes = [f"{n} sequential calls after {warmup} warm-up calls per row, interleaved with the bare server's "
             f"(ratio_p50 = p50 ours / p50 bare; paired_ratio_p50 = median of call-by-call ratios); light tool = "
             f"{LIGHT[0]}{LIGHT[1]}",
             "'trivial via RoboHarness adapter' = the bare server's tool served through the registry, "
             "RoboHarnessMCP and (HTTP) the FastAPI app with its guard: what the server layer itself adds",
             f"machine load average at the end: {load:.1f} on {os.cpu_count()} cores (figures are noisy above ~1)",
             f"8 concurrent HTTP clients x {per_client} calls: {conc['errors']} errors, "
             f"{conc['throughput_calls_s']:.0f} calls/s",
             "targets: " + ", ".join(f"{k}={'met' if v else 'MISSED'}" for k, v in figures["targets"].items())]
    return BenchReport("server", figures, rows, notes)


def _serve(kind: str, argv: list[str]) -> None:
    if kind == "--bare":
        server = bare_server()
        if argv[0] == "stdio":
            server.run("stdio")
        else:
            server.run("streamable-http", host="127.0.0.1", port=int(argv[1]))
        return
    mcp = adapter_server()
    if argv[0] == "stdio":
        mcp.run("stdio")
        return
    import uvicorn

    from server.http_app import create_app
    from server.settings import Settings

    uvicorn.run(create_app(mcp, Settings()), host="127.0.0.1", port=int(argv[1]), log_level="warning")


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] in ("--bare", "--adapter"):
        _serve(sys.argv[1], sys.argv[2:])
