"""`roboharness bench server`: what the tool server adds to an MCP round trip.

The light RoboHarness tools (get_policy_card, list_tasks on a cached suite) are timed in-process, over
stdio and over streamable HTTP against a bare SDK `MCPServer` (lab/bench/server_peers.py), in the same
run, through the same SDK `Client`, on the same transport (stdio and HTTP servers each in their own
process). Two yardsticks, called right next to every RoboHarness call in a rotating order (so the load
of a shared machine falls on all three alike):

* ``bare trivial``: one trivial tool returning an int — the issue's target (≤ 1.25x on every transport);
* ``bare same payload``: the bare server answering the *same* tool name, arguments and precomputed result
  of the same pydantic model — what the harness adds over any server sending that answer.

Ratios are medians of call-by-call ratios, with a 95% interval of that median (order statistics).
Each server runs in its own process (the two yardsticks too: one bare process serving both got two
calls in a row in two rounds of three and stayed warm, while RoboHarness's server never did — an
identical bare server in RoboHarness's place then read 1.1-1.27x). A control pass runs the same
procedure with a third bare server in RoboHarness's place: the figure a server that adds nothing
gets (about 1 when the layout is fair); it is reported, never counted as ours.
Also: CPU milliseconds per call (client + server process, far less load-sensitive than wall time),
the adapter alone (the trivial tool through registry + RoboHarnessMCP), and 8 concurrent HTTP clients
x 200 calls (errors, percentiles). Targets: ≤ 1.25x the bare server on every transport, p50 ≤ 3 ms over
stdio, zero errors.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import anyio
from mcp import Client, StdioServerParameters

from core.paths import PROJECT_ROOT
from lab.bench.server_peers import PAYLOADS_ENV, adapter_server, bare_server
from lab.bench.server_procs import child_pids, cpu_seconds, free_port, server_process
from lab.report import BenchReport
from server.main import build_mcp
from server.settings import Settings

ROOT = PROJECT_ROOT
LIGHT_TOOLS: tuple[tuple[str, dict[str, Any]], ...] = (("get_policy_card", {"name": "tamp"}),
                                                     ("list_tasks", {"suite": "libero_goal", "limit": 1}))
TRIVIAL: tuple[str, dict[str, Any]] = ("trivial", {"n": 1})
SERVERS = [sys.executable, "-m", "lab.bench.server_peers"]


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


def median_ci(values: list[float], z: float = 1.96) -> tuple[float, float, float]:
    """Median and a distribution-free 95% interval for it (ranks n/2 ± z·√n/2 of the sorted values)."""
    v = sorted(values)
    n = len(v)
    half = z * n ** 0.5 / 2
    lo, hi = max(0, int(n / 2 - half)), min(n - 1, int(n / 2 + half + 0.999))
    return statistics.median(v), v[lo], v[hi]


def _measure(connect_ours: Callable[[], Any], connect_bare: Callable[[], Any], calls: list[tuple[str, dict[str, Any]]],
             n: int, warmup: int, connect_same: Callable[[], Any] | None = None) -> dict[str, dict[str, list[float]]]:
    """Per tool: {"ours": ..., "bare": trivial call timed next to it, "same": the bare server's same-payload
    tool (when it has it)}, index-aligned; the order of the three rotates from one round to the next.

    ``connect_same``: a second bare server (its own process over stdio/HTTP) for the same-payload
    yardstick. With one bare process serving both yardsticks, it gets two calls in a row in two rounds
    of three and stays warm while ours never does — measured: an identical bare server put in ours'
    place then reads 1.1-1.27x (the control pass). One process per server, one call each per round."""

    async def main() -> dict[str, dict[str, list[float]]]:
        async with connect_ours() as ours, connect_bare() as bare, (connect_same or connect_bare)() as same_srv:
            names = {t.name for t in (await ours.list_tools()).tools}
            bare_names = {t.name for t in (await same_srv.list_tools()).tools}
            todo = [(name, args) for name, args in calls if name in names]
            out: dict[str, dict[str, list[float]]] = {
                name: {"ours": [], "bare": [], **({"same": []} if name in bare_names else {})} for name, _ in todo}
            for i in range(warmup + n):
                for name, args in todo:
                    seq = [("ours", ours, name, args), ("bare", bare, *TRIVIAL)]
                    if "same" in out[name]:
                        seq.append(("same", same_srv, name, args))
                    k = i % len(seq)
                    times = {label: await _one(c, nm, a) for label, c, nm, a in seq[k:] + seq[:k]}
                    if i >= warmup:
                        for label, t in times.items():
                            out[name][label].append(t)
            return out

    return anyio.run(main)


def _cpu_per_call(connect: Callable[[], Any], name: str, args: dict[str, Any], n: int, warmup: int,
                  server_pid: int | None = None) -> float:
    """CPU milliseconds per round trip, client and server process together: unlike wall time, this
    hardly depends on what else the machine is running."""

    async def main() -> float:
        before = child_pids()
        async with connect() as client:
            pid = server_pid
            if pid is None:
                new = child_pids() - before
                pid = min(new) if new else None  # a spawned stdio server
            for _ in range(warmup):
                await _one(client, name, args)
            c0, s0 = time.process_time(), cpu_seconds(pid)
            for _ in range(n):
                await _one(client, name, args)
            return 1000 * ((time.process_time() - c0) + (cpu_seconds(pid) - s0)) / n

    return anyio.run(main)


def _env(home: str) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROBOHARNESS_HOME=home, MUJOCO_GL=env.get("MUJOCO_GL", "egl"), PYTHONHASHSEED="0",
               ROBOHARNESS_LOG_LEVEL="WARNING")
    return env


def _ours_exe() -> list[str]:
    return [str(Path(sys.executable).parent / "roboharness")]


def _concurrent(url: str, clients: int, calls: int) -> dict[str, Any]:
    name, args = LIGHT_TOOLS[0]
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
    return {"tool": name, "clients": clients, "calls_per_client": calls, "errors": errors,
            "p50_ms": _pct(latencies, 0.5), "p95_ms": _pct(latencies, 0.95),
            "throughput_calls_s": len(latencies) / wall}


def _payloads(server: Any) -> dict[str, dict[str, Any]]:
    """The light tools' answers, computed once by our own handlers, for the bare same-payload tools."""
    out = {}
    for name, args in LIGHT_TOOLS:
        t = server.registry.get(name)
        out[name] = t.handler(server.registry.validate(name, args), server.context).model_dump(mode="json")
    return out


def _row(transport: str, tool: str, t: list[float], **extra: Any) -> dict[str, Any]:
    return {"transport": transport, "tool": tool, "p50_ms": statistics.median(t), "p95_ms": _pct(t, 0.95), **extra}


def _ratio(a: list[float], b: list[float]) -> tuple[float, float, float]:
    return median_ci([x / y for x, y in zip(a, b, strict=True)])


class _Table:
    """Rows and figures of the run, filled transport by transport."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []
        self.figures: dict[str, Any] = {}

    def record(self, transport: str, out: dict[str, dict[str, list[float]]]) -> None:
        bare_all = [x for d in out.values() for x in d["bare"]]
        self.rows.append(_row(transport, "bare trivial", bare_all, vs_bare_trivial="1", vs_bare_same_payload=""))
        self.figures[f"{transport}.bare.p50_ms"] = statistics.median(bare_all)
        for name, d in out.items():
            r, lo, hi = _ratio(d["ours"], d["bare"])
            f = self.figures
            f[f"{transport}.{name}.p50_ms"] = statistics.median(d["ours"])
            f[f"{transport}.{name}.ratio"] = r
            f[f"{transport}.{name}.ratio_ci95"] = [lo, hi]
            f[f"{transport}.{name}.ratio_of_p50s"] = statistics.median(d["ours"]) / statistics.median(d["bare"])
            same = ""
            if "same" in d:
                s, slo, shi = _ratio(d["ours"], d["same"])
                f[f"{transport}.{name}.vs_same_payload"] = s
                f[f"{transport}.{name}.vs_same_payload_ci95"] = [slo, shi]
                f[f"{transport}.bare_same_payload.{name}.p50_ms"] = statistics.median(d["same"])
                same = f"{s:.3f} [{slo:.3f}, {shi:.3f}]"
                self.rows.append(_row(transport, f"bare same payload ({name})", d["same"],
                                      vs_bare_trivial=f"{_ratio(d['same'], d['bare'])[0]:.3f}",
                                      vs_bare_same_payload="1"))
            self.rows.append(_row(transport, name, d["ours"], vs_bare_trivial=f"{r:.3f} [{lo:.3f}, {hi:.3f}]",
                                  vs_bare_same_payload=same))

    def control(self, transport: str, out: dict[str, dict[str, list[float]]]) -> None:
        """The A/A pass: a second bare server answering the same payload, in RoboHarness's place."""
        for name, d in out.items():
            r, lo, hi = _ratio(d["ours"], d["bare"])
            s, slo, shi = _ratio(d["ours"], d["same"])
            self.figures[f"{transport}.control.{name}.ratio"] = r
            self.figures[f"{transport}.control.{name}.vs_same_payload"] = s
            self.rows.append(_row(transport, f"control: bare same payload in RoboHarness's place ({name})", d["ours"],
                                  vs_bare_trivial=f"{r:.3f} [{lo:.3f}, {hi:.3f}]",
                                  vs_bare_same_payload=f"{s:.3f} [{slo:.3f}, {shi:.3f}]"))

    def adapter(self, transport: str, out: dict[str, dict[str, list[float]]]) -> None:
        d = out["trivial"]
        r, lo, hi = _ratio(d["ours"], d["bare"])
        self.figures[f"{transport}.adapter_trivial.ratio"] = r
        self.rows.append(_row(transport, "trivial via RoboHarness adapter", d["ours"],
                              vs_bare_trivial=f"{r:.3f} [{lo:.3f}, {hi:.3f}]", vs_bare_same_payload=""))

    def cpu(self, transport: str, ours: dict[str, float], bare: float) -> None:
        self.figures[f"{transport}.bare.cpu_ms_per_call"] = bare
        self.rows.append({"transport": transport, "tool": "bare trivial, CPU ms per call", "p50_ms": bare,
                          "p95_ms": "", "vs_bare_trivial": "1", "vs_bare_same_payload": ""})
        for name, o in ours.items():
            self.figures[f"{transport}.{name}.cpu_ms_per_call"] = o
            self.figures[f"{transport}.{name}.cpu_ratio"] = o / bare
            self.rows.append({"transport": transport, "tool": f"{name}, CPU ms per call", "p50_ms": o, "p95_ms": "",
                              "vs_bare_trivial": f"{o / bare:.3f}", "vs_bare_same_payload": ""})


def run(quick: bool = False) -> BenchReport:

    # quick (lab/bench/quick.py): fewer calls, and over stdio and HTTP only the measured pass (the
    # control, CPU and adapter passes run in-process); every server process costs seconds to start
    n, warmup = (50, 10) if quick else (600, 60)
    per_client = 20 if quick else 200
    home = tempfile.mkdtemp(prefix="rh-bench-")
    os.environ.setdefault("ROBOHARNESS_HOME", home)
    calls = list(LIGHT_TOOLS)
    tab = _Table()

    def cpu(transport: str, ours_c: Callable[[], Any], bare_c: Callable[[], Any], pid_o: int | None,
            pid_b: int | None) -> None:
        # In-process the server is this process: count its CPU once (server pid -1 adds nothing).
        same = pid_o == os.getpid()
        ours = {name: _cpu_per_call(ours_c, name, args, n, warmup, -1 if same else pid_o) for name, args in calls}
        tab.cpu(transport, ours, _cpu_per_call(bare_c, *TRIVIAL, n, warmup, -1 if same else pid_b))

    # in-process
    ours_server = build_mcp(Settings(resources_dir=Path(home) / "resources"))
    try:
        payloads = _payloads(ours_server)
        def bare_c() -> Any:
            return Client(bare_server(payloads))

        tab.record("in-process", _measure(lambda: Client(ours_server), bare_c, calls, n, warmup, bare_c))
        tab.control("in-process", _measure(bare_c, bare_c, calls, n, warmup, bare_c))
        cpu("in-process", lambda: Client(ours_server), lambda: Client(bare_server({})), os.getpid(), os.getpid())
        tab.adapter("in-process", _measure(lambda: Client(adapter_server()), lambda: Client(bare_server({})),
                                           [TRIVIAL], n, warmup))
    finally:
        ours_server.context.service("sessions").close_all()

    # stdio
    env = _env(home)
    env[PAYLOADS_ENV] = json.dumps(payloads)
    ours_params = StdioServerParameters(command=_ours_exe()[0], args=["serve", "--stdio"], env=env, cwd=str(ROOT))
    bare_params = StdioServerParameters(command=SERVERS[0], args=[*SERVERS[1:], "--bare", "stdio"], env=env,
                                        cwd=str(ROOT))
    # every Client(params) spawns its own server process: trivial and same-payload yardsticks apart
    tab.record("stdio", _measure(lambda: Client(ours_params), lambda: Client(bare_params), calls, n, warmup,
                                 lambda: Client(bare_params)))
    if not quick:
        cpu("stdio", lambda: Client(ours_params), lambda: Client(bare_params), None, None)
        tab.control("stdio", _measure(lambda: Client(bare_params), lambda: Client(bare_params), calls, n, warmup,
                                      lambda: Client(bare_params)))
        adapter_params = StdioServerParameters(command=SERVERS[0], args=[*SERVERS[1:], "--adapter", "stdio"],
                                               env=env, cwd=str(ROOT))
        tab.adapter("stdio", _measure(lambda: Client(adapter_params), lambda: Client(bare_params), [TRIVIAL], n,
                                      warmup))

    # streamable HTTP (each server in its own process)
    p1, p2, p5 = free_port(), free_port(), free_port()
    with server_process(_ours_exe() + ["serve", "--http", "--port", str(p1)], env, p1) as (url, pid1), \
            server_process([*SERVERS, "--bare", "http", str(p2)], env, p2) as (bare_url, pid2), \
            server_process([*SERVERS, "--bare", "http", str(p5)], env, p5) as (same_url, _):
        tab.record("http", _measure(lambda: Client(url), lambda: Client(bare_url), calls, n, warmup,
                                    lambda: Client(same_url)))
        if not quick:
            cpu("http", lambda: Client(url), lambda: Client(bare_url), pid1, pid2)
        conc = _concurrent(url, 8, per_client)
    if quick:
        return _report(tab, conc, n, warmup, per_client)
    p3, p4 = free_port(), free_port()
    with server_process([*SERVERS, "--adapter", "http", str(p3)], env, p3) as (a_url, _), \
            server_process([*SERVERS, "--bare", "http", str(p2)], env, p2) as (bare_url, _), \
            server_process([*SERVERS, "--bare", "http", str(p4)], env, p4) as (control_url, _), \
            server_process([*SERVERS, "--bare", "http", str(p5)], env, p5) as (same_url, _):
        tab.control("http", _measure(lambda: Client(control_url), lambda: Client(bare_url), calls, n, warmup,
                                     lambda: Client(same_url)))
        tab.adapter("http", _measure(lambda: Client(a_url), lambda: Client(bare_url), [TRIVIAL], n, warmup))
    return _report(tab, conc, n, warmup, per_client)


def _report(tab: _Table, conc: dict[str, Any], n: int, warmup: int, per_client: int) -> BenchReport:
    figures = tab.figures
    figures["http.concurrent"] = conc
    tab.rows.append({"transport": "http, 8 clients", "tool": conc["tool"], "p50_ms": conc["p50_ms"],
                     "p95_ms": conc["p95_ms"], "vs_bare_trivial": "", "vs_bare_same_payload": ""})
    light = [name for name, _ in LIGHT_TOOLS]
    ratios = {k: v for k, v in figures.items() if k.endswith(".ratio") and k.split(".")[1] in light}
    figures["worst_ratio"] = max(ratios.values())
    figures["worst_ratio_at"] = max(ratios, key=ratios.__getitem__)
    same = [v for k, v in figures.items() if k.endswith(".vs_same_payload") and ".control." not in k]
    figures["worst_vs_same_payload"] = max(same) if same else None
    figures["worst_control_ratio"] = max(v for k, v in figures.items() if ".control." in k and k.endswith(".ratio"))
    figures["worst_cpu_ratio"] = max(v for k, v in figures.items() if k.endswith(".cpu_ratio"))
    figures["worst_adapter_ratio"] = max(v for k, v in figures.items() if k.endswith(".adapter_trivial.ratio"))
    stdio_p50 = max(figures[f"stdio.{name}.p50_ms"] for name in light)
    figures["targets"] = {"ratio_le_1.25": figures["worst_ratio"] <= 1.25,
                          "stdio_p50_le_3ms": stdio_p50 <= 3.0,
                          "concurrent_zero_errors": conc["errors"] == 0}
    figures["stdio_bare_p50_le_3ms"] = figures["stdio.bare.p50_ms"] <= 3.0
    load = os.getloadavg()[0]
    figures["load_average_1min"] = load
    notes = [f"{n} calls per tool after {warmup} warm-up rounds; each RoboHarness call is timed next to a bare "
             "trivial call and a bare same-payload call, in a rotating order; vs_* = median of call-by-call ratios "
             "[95% interval of the median]",
             "bare same payload = a bare MCPServer answering the same tool name and arguments with the precomputed "
             "result (same pydantic model): what the harness adds beyond what the answer itself costs",
             "control = the same procedure with a second bare same-payload server in RoboHarness's place (its own "
             "process, always called cold, as RoboHarness is): what a server that adds nothing scores; "
             f"worst control ratio {figures['worst_control_ratio']:.3f}",
             "'trivial via RoboHarness adapter' = the bare server's tool served through the registry, "
             "RoboHarnessMCP and (HTTP) the FastAPI app with its guard: what the server layer itself adds",
             f"machine load average at the end: {load:.1f} on {os.cpu_count()} cores (figures are noisy above ~1)",
             f"8 concurrent HTTP clients x {per_client} calls of {conc['tool']}: {conc['errors']} errors, "
             f"{conc['throughput_calls_s']:.0f} calls/s",
             f"stdio p50: RoboHarness {stdio_p50:.2f} ms (slowest light tool), bare trivial "
             f"{figures['stdio.bare.p50_ms']:.2f} ms" + ("" if figures["stdio_bare_p50_le_3ms"] else
                                                         " — the bare SDK server itself is above 3 ms here"),
             "targets: " + ", ".join(f"{k}={'met' if v else 'MISSED'}" for k, v in figures["targets"].items())]
    return BenchReport("server", figures, tab.rows, notes)
