"""``roboharness bench all [--quick]``: every benchmark in turn, each in a process of its own, timed.

Each benchmark runs as ``roboharness bench NAME`` would (its own bench-results/NAME.json; its output
is echoed on this process's stderr as it goes) in a child process, so none inherits another's warm
caches or loaded models (they share the data home, as separate calls do). The report is one row per
benchmark: whether it finished, its wall seconds and the CPU seconds of its process tree (what it
costs on an idle machine, nearly whatever else the machine runs), against the one-minute budget of
``--quick`` (lab/bench/quick.py).
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from lab.report import BenchReport

QUICK_BUDGET_S = 60.0


def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_every(names: Sequence[str], quick: bool, log: Callable[[str], None] | None = None,
              echo: Callable[[str], Any] = sys.stderr.write) -> BenchReport:
    """``log`` gets a line as each benchmark starts and ends, ``echo`` every line of its output."""
    log = log or (lambda m: print(m, file=sys.stderr, flush=True))
    rows: list[dict[str, Any]] = []
    load_before = os.getloadavg()[0]
    for i, name in enumerate(names, 1):
        log(f"[bench all {i}/{len(names)}] {name}{' --quick' if quick else ''} ...")
        cmd = [sys.executable, "-m", "cli.main", "bench", name] + (["--quick"] if quick else [])
        cpu0, t0 = _children_cpu_s(), time.monotonic()
        last = ""  # the last line it printed: what a failed benchmark's error says
        with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) as proc:
            assert proc.stdout is not None
            for line in proc.stdout:
                echo(line)
                last = line.strip() or last
        wall, cpu = time.monotonic() - t0, _children_cpu_s() - cpu0
        row: dict[str, Any] = {"benchmark": name, "ok": proc.returncode == 0, "wall_s": round(wall, 1),
                               "cpu_s": round(cpu, 1)}
        if quick:
            row["within_budget"] = cpu <= QUICK_BUDGET_S
        if proc.returncode != 0:
            row["error"] = (last or "(no output)")[:200]
        rows.append(row)
        log(f"[bench all {i}/{len(names)}] {name}: {'ok' if row['ok'] else 'FAILED'} in {wall:.0f} s "
            f"({cpu:.0f} s of CPU)")
    load_after = os.getloadavg()[0]
    figures: dict[str, Any] = {  # each benchmark's times are in its row
        "benchmarks": len(rows), "failed": [r["benchmark"] for r in rows if not r["ok"]],
        "load_average_1min": {"before": load_before, "after": load_after}, "cores": os.cpu_count(),
    }
    notes = [f"each benchmark in its own process; cpu_s = user + system seconds of its process tree; load "
             f"average {load_before:.1f} before, {load_after:.1f} after, on {os.cpu_count()} cores"]
    if quick:
        over = [r["benchmark"] for r in rows if not r["within_budget"]]
        figures["over_budget"] = over
        notes.append(f"--quick budget: {QUICK_BUDGET_S:.0f} s of CPU each; over it: {', '.join(over) or 'none'}")
    return BenchReport("all", figures, rows, notes)
