"""`roboharness demo`: one episode (roboharness_lh's, or a user suite's), end to end through MCP, with
progress output and the episode's film."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from sim.suites import list_tasks

DEFAULT_SUITE = "roboharness_lh"
# Class 9 shows the parts at work in under two minutes: TAMP places the bowls, refuses the ramekin
# (not in its object set) before acting, and a learned policy takes over through a Memory Bridge.
DEFAULT_TASK = "lh09_side_center_bowls"


def resolve_task(task: str | None, suite: str = DEFAULT_SUITE) -> str:
    """The task of ``suite`` a name means: the default (roboharness_lh's, else the suite's first), an exact
    name, or a unique prefix ("lh07"); SystemExit naming the tasks otherwise."""

    names = [t.name for t in list_tasks(suite)]
    if task is None:
        return DEFAULT_TASK if suite == DEFAULT_SUITE else names[0]
    if task in names:
        return task
    matches = [n for n in names if n.startswith(task)]
    if len(matches) == 1:
        return matches[0]
    what = f"matches {len(matches)} tasks ({', '.join(matches)})" if matches else "matches no task"
    raise SystemExit(f"--task {task!r} {what} of {suite}: {', '.join(names)}")


def run_demo(task: str | None = None, seed: int = 0, out_dir: str = "runs/demo", transport: str = "memory",
             suite: str = DEFAULT_SUITE) -> int:
    from lab.eval.episode import run_episode

    t0 = time.perf_counter()

    def log(msg: str) -> None:
        print(f"[{time.perf_counter() - t0:7.1f}s] {msg}", flush=True)

    last = {"t": 0.0}

    def progress(tool: str, done: float, total: float | None, message: str | None) -> None:
        now = time.perf_counter()
        if now - last["t"] < 5.0 and not (total and done >= total):
            return  # one line every five seconds is enough on a terminal
        last["t"] = now
        frac = f"{done:.0f}/{total:.0f}" if total else f"{done:.0f}"
        print(f"           {tool}: {frac} {message or ''}", flush=True)

    task = resolve_task(task, suite)
    out = Path(out_dir) / f"{task}-seed{seed}"
    log(f"RoboHarness demo: {suite}/{task}, seed {seed}, MCP transport '{transport}'")
    report = run_episode(suite, task, seed, transport=transport, out_dir=out, record_video=True,
                         log=log, on_progress=progress)
    log(f"result: {'SUCCESS' if report.success else 'FAILURE'}, progress {report.progress or 0:.2f}")
    for name, path in report.artifacts.items():
        log(f"{name}: {path}")
    print()
    print(Path(report.artifacts["report"]).read_text() if "report" in report.artifacts else "")
    return 0 if report.error is None else 1


if __name__ == "__main__":
    sys.exit(run_demo())
