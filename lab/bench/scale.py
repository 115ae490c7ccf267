"""`roboharness bench scale [--quick]`: what running beyond one process costs and whether it loses anything.

1. **Executor overhead**: the same work on the process pool and on a local Ray cluster, both with
   two workers. Full run: real evaluation episodes (libero_goal, the scripted agent over MCP, TAMP in
   MuJoCo), dev seeds. ``--quick``: synthetic CPU-bound tasks of fixed work (no simulator), which
   isolate the executor's own cost. Per item: the makespan share (wall x workers / items) and the
   dispatch cost (a task's wall time from submission to result minus its run time inside the worker).
2. **Memory latency**, SQLite against PostgreSQL (a throw-away cluster with PostgreSQL's durable
   defaults), on banks of 10^4 and 10^5 nodes shaped like lab/bench/memory.py's: write throughput
   (nodes/s, one trajectory per transaction) and Retrieve(g, o) latency with the query embeddings given.
3. **Concurrent writers**: 4 processes x 50 trajectories at once into the same statistics cells:
   trajectories lost and statistics counts against what the writers say they wrote.
4. **kill -9 mid-transaction**: a writer SIGKILLed inside a trajectory's transaction (its nodes
   inserted, not committed), several times per backend: partial trajectories left behind.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import shutil
import signal
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from lab.bench.memory import POLICIES, TEXT_DIM, VIS_DIM, build_bank
from lab.eval.run import make_jobs, run_job
from lab.executor import Executor, PoolExecutor, RayExecutor
from lab.pg_cluster import ThrowawayCluster
from lab.report import BenchReport
from memory_store import stats as stats_mod
from memory_store.db import MemoryStore
from memory_store.encoders import PrecomputedEncoder, normalize_rows
from memory_store.records import NodeRecord, TrajectoryRecord

TEXT = PrecomputedEncoder("text", "bench-text", "1", TEXT_DIM)
VIS = PrecomputedEncoder("visual", "bench-vis", "1", VIS_DIM)
WORKERS = 2


# ---- 1. executor overhead --------------------------------------------------------------------
def fixed_work(seconds: float) -> float:
    """About ``seconds`` of one core's arithmetic (the same amount of work whatever the executor)."""
    rng = np.random.default_rng(0)
    a = rng.normal(size=(96, 96))
    t0, n = time.perf_counter(), 0
    while time.perf_counter() - t0 < seconds:
        a = np.tanh(a @ a.T / 96.0)
        n += 1
    return float(n)


def _time_executor(ex: Executor, fn: Any, items: list[Any]) -> dict[str, Any]:
    t0 = time.perf_counter()
    outs = list(ex.map(fn, items))
    makespan = time.perf_counter() - t0
    failed = [o for o in outs if o.error]
    runs = [o.run_s for o in outs if not o.error]
    dispatch = [o.wall_s - o.run_s for o in outs if not o.error]
    return {"items": len(items), "failed": len(failed), "makespan_s": makespan,
            "per_item_s": makespan * ex.workers / len(items), "mean_run_s": float(np.mean(runs)) if runs else None,
            "mean_dispatch_s": float(np.mean(dispatch)) if dispatch else None,
            "values": [o.value for o in sorted(outs, key=lambda o: o.index)]}


def executor_overhead(quick: bool, workdir: Path) -> dict[str, Any]:
    fn: Callable[[Any], Any]  # fixed_work on seconds, or run_job on jobs
    items: list[Any]
    if quick:
        fn, items, what = fixed_work, [0.5] * 4, "4 synthetic tasks of 0.5 s CPU work"
    else:
        jobs = make_jobs(
            "libero_goal", 2, ["full"], 0, ["put_the_bowl_on_the_plate", "open_the_middle_drawer_of_the_cabinet"]
        )
        fn, items, what = run_job, jobs, f"{len(jobs)} libero_goal episodes (seeds 0-1, dev), scripted agent, full"
    out: dict[str, Any] = {"work": what, "workers": WORKERS}
    for kind in ("pool", "ray"):
        home = workdir / f"home_{kind}"  # each arm learns from nothing but its own episodes
        home.mkdir()
        os.environ["ROBOHARNESS_HOME"] = str(home)
        t0 = time.perf_counter()
        ex: Executor = PoolExecutor(WORKERS) if kind == "pool" else RayExecutor(workers=WORKERS)
        started = time.perf_counter() - t0
        with ex:
            timing = _time_executor(ex, fn, items)
        timing["start_s"] = started
        out[kind] = timing
    pool, ray = out["pool"], out["ray"]
    out["overhead_pct"] = 100.0 * (ray["per_item_s"] - pool["per_item_s"]) / pool["per_item_s"]
    if not quick:
        key = ("success", "progress")
        out["same_results"] = ([{k: r.get(k) for k in key} for r in ray["values"]] ==
                               [{k: r.get(k) for k in key} for r in pool["values"]])
        out["successes"] = {k: sum(bool(r.get("success")) for r in out[k]["values"]) for k in ("pool", "ray")}
    for k in ("pool", "ray"):
        out[k].pop("values")
    return out


# ---- 2. memory latency ------------------------------------------------------------------------
def memory_latency(location: str, n_nodes: int, n_queries: int, seed: int) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    built = build_bank(location, n_nodes, rng)
    store: MemoryStore = built["store"]
    try:
        instr_emb, node_instr, vis = built["instr_emb"], built["node_instr"], built["vis"]
        lat = []
        for _ in range(n_queries):
            j = int(rng.integers(len(node_instr)))
            q_text = normalize_rows(instr_emb[node_instr[j]] + rng.normal(size=TEXT_DIM) / np.sqrt(TEXT_DIM))
            q_vis = normalize_rows(vis[j] + 1.2 * rng.normal(size=VIS_DIM) / np.sqrt(VIS_DIM))
            t = time.perf_counter()
            store.retrieve("", text_embedding=q_text, visual_embedding=q_vis, k_text=256, k_vis=10)
            lat.append(time.perf_counter() - t)
        t = time.perf_counter()
        with MemoryStore(location, TEXT, VIS, image_mode="none") as other:  # a new process's first open
            open_s = time.perf_counter() - t
            assert other.counts()["nodes"] == n_nodes
        return {"nodes": n_nodes, "write_nodes_per_s": n_nodes / built["insert_s"],
                "retrieve_p50_ms": 1e3 * float(np.percentile(lat, 50)),
                "retrieve_p95_ms": 1e3 * float(np.percentile(lat, 95)), "open_s": open_s}
    finally:
        store.close()


# ---- 3. concurrent writers ----------------------------------------------------------------------
def _record(rng: np.random.Generator, success: bool, scene: str) -> tuple[TrajectoryRecord, np.ndarray]:
    n = int(rng.integers(20, 80))
    nodes = [NodeRecord("shared task", rng.normal(size=16).astype(np.float32), None, 0.05 * i) for i in range(n)]
    rec = TrajectoryRecord(POLICIES[int(rng.integers(4))], "shared task", "synthetic", nodes, success,
                           {"scene": scene}, duration_s=0.05 * n)
    return rec, rng.normal(size=(n, VIS_DIM))


def _writer(location: str, n: int, k: int, barrier: Any, results: Any) -> None:
    rng = np.random.default_rng(1000 + k)
    vec = np.ones(TEXT_DIM)
    with MemoryStore(location, TEXT, VIS, image_mode="none") as store:
        barrier.wait(timeout=120)
        tally: Counter[str] = Counter()
        ids, nodes = [], 0
        for _ in range(n):
            success, scene = bool(rng.integers(2)), f"scene{int(rng.integers(2))}"
            rec, vis = _record(rng, success, scene)
            ids.append(store.add_trajectory(rec, text_embeddings={"shared task": vec}, visual_embeddings=vis))
            tally[f"{scene}|{int(success)}"] += 1
            nodes += len(rec.nodes)
    results.put((ids, dict(tally), nodes))


def concurrent_writers(location: str, writers: int = 4, per_writer: int = 50) -> dict[str, Any]:
    MemoryStore(location, TEXT, VIS, image_mode="none").close()
    ctx = mp.get_context("spawn")
    barrier, results = ctx.Barrier(writers + 1), ctx.Queue()
    procs = [ctx.Process(target=_writer, args=(location, per_writer, k, barrier, results)) for k in range(writers)]
    for p in procs:
        p.start()
    barrier.wait(timeout=120)
    t0 = time.perf_counter()
    got = [results.get(timeout=600) for _ in procs]
    wall = time.perf_counter() - t0
    for p in procs:
        p.join(timeout=60)
    ids = [i for g in got for i in g[0]]
    tally: Counter[str] = Counter()
    for g in got:
        tally.update(g[1])
    with MemoryStore(location, TEXT, VIS, image_mode="none") as store:
        trajs = store.counts()["trajectories"]
        stored = {t.id for t in store.list_trajectories(limit=10 * trajs + 10)}
        cells = {s.group["scene"]: s for s in store.statistics(group_by=("scene",))}
        exact = all(cells[sc].successes == tally[f"{sc}|1"] and cells[sc].failures == tally[f"{sc}|0"]
                    for sc in ("scene0", "scene1"))
        ok = store.integrity()["ok"]
    expected = writers * per_writer
    return {"writers": writers, "per_writer": per_writer, "trajectories": trajs,
            "lost": expected - len(set(ids) & stored), "statistics_exact": exact,
            "integrity_ok": ok, "nodes_per_s": sum(g[2] for g in got) / wall}


# ---- 4. kill -9 mid-transaction -----------------------------------------------------------------
def _paused_writer(location: str, commits: int, mid: Any) -> None:
    rng = np.random.default_rng(7)
    vec = np.ones(TEXT_DIM)
    store = MemoryStore(location, TEXT, VIS, image_mode="none")
    for _ in range(commits):
        rec, vis = _record(rng, True, "scene0")
        store.add_trajectory(rec, text_embeddings={"shared task": vec}, visual_embeddings=vis)

    def hold(*args: Any, **kwargs: Any) -> None:  # inside the transaction, after the nodes' insert
        mid.set()
        threading.Event().wait(600)  # SIGKILLed here

    stats_mod.record = hold  # type: ignore[assignment]
    rec, vis = _record(rng, True, "scene0")
    store.add_trajectory(rec, text_embeddings={"shared task": vec}, visual_embeddings=vis)


def kill_mid_transaction(location_of: Any, kills: tuple[int, ...]) -> dict[str, Any]:
    ctx = mp.get_context("spawn")
    partial, survived, committed_total = 0, 0, 0
    for commits in kills:
        location = location_of()
        mid = ctx.Event()
        p = ctx.Process(target=_paused_writer, args=(location, commits, mid))
        p.start()
        if not mid.wait(timeout=300):
            p.kill()
            raise RuntimeError("the writer never reached its transaction")
        os.kill(p.pid or 0, signal.SIGKILL)
        p.join(timeout=60)
        with MemoryStore(location, TEXT, VIS, image_mode="none") as store:
            report = store.integrity()
            trajs = store.list_trajectories(limit=10_000)
            partial += sum(1 for t in trajs if len(store.get_trajectory(t.id)[1]) != t.n_nodes)
            partial += max(0, len(trajs) - commits)  # the killed one must not be there at all
            survived += int(report["ok"] and len(trajs) == commits)
            committed_total += commits
    return {"kills": len(kills), "partial_trajectories": partial, "banks_intact": survived,
            "committed_kept": committed_total}


# ---- the benchmark ----------------------------------------------------------------------------
def _row(figure: str, measured: str, target: str = "") -> dict[str, str]:
    return {"figure": figure, "measured": measured, "target": target}


def run(quick: bool = False) -> BenchReport:
    workdir = Path(tempfile.mkdtemp(prefix="rh-scale-"))
    saved_home = os.environ.get("ROBOHARNESS_HOME")
    figures: dict[str, Any] = {}
    rows: list[dict[str, Any]] = []
    try:
        with ThrowawayCluster(durable=True) as pg:
            banks = {"sqlite": lambda: str(workdir / f"m{time.monotonic_ns()}.sqlite"), "postgresql": pg.new_bank_url}
            sizes = (5_000,) if quick else (10_000, 100_000)
            for backend, new in banks.items():
                for n in sizes:
                    r = memory_latency(new(), n, 50 if quick else 300, seed=n)
                    figures[f"memory_{backend}_{n}"] = r
                    rows += [_row(f"{backend} write, {n:.0e} nodes", f"{r['write_nodes_per_s']:.0f} nodes/s",
                                  ">= 1,000 nodes/s"),
                             _row(f"{backend} retrieve p50 / p95, {n:.0e} nodes",
                                  f"{r['retrieve_p50_ms']:.2f} / {r['retrieve_p95_ms']:.2f} ms", "p50 <= 5 ms at 1e5"),
                             _row(f"{backend} open a bank of {n:.0e} nodes (index and cache rebuilt)",
                                  f"{r['open_s']:.2f} s")]
                    print(rows[-3:], flush=True)
                c = concurrent_writers(new(), per_writer=5 if quick else 50)
                figures[f"concurrent_{backend}"] = c
                rows.append(_row(f"{backend} {c['writers']} concurrent writers x {c['per_writer']} trajectories",
                                 f"{c['lost']} lost, statistics {'exact' if c['statistics_exact'] else 'WRONG'}, "
                                 f"{c['nodes_per_s']:.0f} nodes/s together", "0 lost, exact"))
                k = kill_mid_transaction(new, (3,) if quick else (1, 5, 20, 50))
                figures[f"kill9_{backend}"] = k
                rows.append(_row(f"{backend} kill -9 mid-transaction x{k['kills']}",
                                 f"{k['partial_trajectories']} partial trajectories, {k['banks_intact']}/{k['kills']} "
                                 "banks intact", "0 partial"))
                print(rows[-2:], flush=True)
        ex = executor_overhead(quick, workdir)
        figures["executor"] = ex
        for kind in ("pool", "ray"):
            e = ex[kind]
            rows.append(_row(f"{kind}: {ex['work']}, {ex['workers']} workers",
                             f"{e['per_item_s']:.2f} s per item (run {e['mean_run_s']:.2f} s, dispatch "
                             f"{e['mean_dispatch_s']:.3f} s), start {e['start_s']:.1f} s, {e['failed']} failed"))
        same = f", same results: {ex['same_results']}" if "same_results" in ex else ""
        rows.append(_row("Ray against the pool, per item", f"{ex['overhead_pct']:+.1f}%{same}", "<= 5%"))
    finally:
        if saved_home is None:
            os.environ.pop("ROBOHARNESS_HOME", None)
        else:
            os.environ["ROBOHARNESS_HOME"] = saved_home
        shutil.rmtree(workdir, ignore_errors=True)
    big = "100000" if not quick else "5000"
    notes = [
        "targets: Ray per-item overhead <= 5% of the pool's; retrieval p50 <= 5 ms at 1e5 nodes; writes >= 1,000 "
        "nodes/s; concurrent writers 0 lost and statistics exact; kill -9: 0 partial trajectories",
        f"measured: Ray {ex['overhead_pct']:+.1f}% ({ex['work']}); PostgreSQL p50 "
        f"{figures[f'memory_postgresql_{big}']['retrieve_p50_ms']:.2f} ms and "
        f"{figures[f'memory_postgresql_{big}']['write_nodes_per_s']:.0f} nodes/s at {int(big):.0e} nodes",
        "per item = makespan x workers / items (core-seconds of one item, queueing included); dispatch = a "
        "task's wall time from submission to result minus its run time in the worker; start = the executor's "
        "start (the Ray cluster's, the pool's first spawn is inside its items)",
        *(["--quick: the tasks are 0.5 s of work, so the Ray figure is its fixed cost per task (serialising, a "
            "worker's first import of the task's module) against almost nothing; the 5% target is for episodes "
            "(the full run)"] if quick else []),
        "retrieval latency excludes encoding the query (MiniLM ~3-12 ms per new sentence); PostgreSQL runs on "
        "this machine with its durable defaults (fsync on); on a remote server add one network round trip "
        "per query for the change check",
    ]
    return BenchReport("scale", figures, rows, notes)
