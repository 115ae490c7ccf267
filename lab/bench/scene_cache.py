"""Scene descriptions of every task's first dev start, cached on disk, as the agent receives them.

Building a LIBERO scene costs 3-18 s here, so the language benchmark describes each of the 140 tasks'
scenes once: ``start_session`` (LIBERO's fixed initial state 0, or seed 0 of a sampled suite: the first
dev start of core.split) → ``describe_scene`` → ``end_session``, through an in-process MCP client session
exactly as the scripted agent calls them. One JSON file per task under the data home, written as soon as
it is described, so an interrupted build resumes where it stopped. Each file carries a fingerprint of
what shapes a description (the scene-description and perception code, the task's BDDL file): a stale
entry is described again, never reused.

``python -m lab.bench.scene_cache --suite libero_90 --minutes 20`` builds one suite's missing entries
within a time budget (run it through the machine's heavy-job slots; rerun until it reports none missing).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from agent.client import HarnessClient, Trace, connect
from core.paths import PROJECT_ROOT, data_home
from server.main import build_mcp
from sim.suites import LH_SUITE, LIBERO_SUITES, list_tasks
from sim.types import TaskSpec

SUITES: tuple[str, ...] = (*LIBERO_SUITES, LH_SUITE)
# what a description depends on besides the task itself
_SOURCES = ("tools/understanding/scene.py", "tools/understanding/tools.py", "sim/session.py", "sim/perception.py",
            "sim/frame.py")


def cache_dir() -> Path:
    path = data_home() / "cache" / "scene_descriptions"
    path.mkdir(parents=True, exist_ok=True)
    return path


def first_dev_start(task: TaskSpec) -> dict[str, int]:
    """start_session's arguments for a task's first dev start (core.split): init state 0, or seed 0."""
    return {"seed": 0} if task.suite == LH_SUITE else {"seed": 0, "init_state": 0}


def fingerprint(task: TaskSpec) -> str:
    h = hashlib.sha256()
    for rel in _SOURCES:
        h.update((PROJECT_ROOT / rel).read_bytes())
    h.update(Path(task.bddl_path).read_bytes())
    h.update(json.dumps(first_dev_start(task), sort_keys=True).encode())
    return h.hexdigest()[:16]


def _path(task: TaskSpec) -> Path:
    return cache_dir() / f"{task.suite}__{task.name}.json"


def cached(task: TaskSpec) -> dict[str, Any] | None:
    """The stored entry of ``task`` when it is there and current, else None."""
    path = _path(task)
    if not path.exists():
        return None
    entry = json.loads(path.read_text())
    return entry if entry.get("fingerprint") == fingerprint(task) else None


def all_tasks(suites: Iterable[str] = SUITES) -> list[TaskSpec]:
    return [t for s in suites for t in list_tasks(s)]


async def describe_tasks(tasks: list[TaskSpec], deadline: float | None = None,
                         log: Callable[[str], None] = lambda msg: None) -> dict[tuple[str, str], dict[str, Any]]:
    """Each task's entry, from the cache or described now (and stored) until ``deadline`` (time.monotonic)."""
    out: dict[tuple[str, str], dict[str, Any]] = {}
    todo = []
    for t in tasks:
        entry = cached(t)
        if entry is None:
            todo.append(t)
        else:
            out[(t.suite, t.name)] = entry
    if not todo:
        return out
    async with connect("memory", server=build_mcp()) as mcp:
        c = HarnessClient(mcp, Trace(seed=0))
        for t in todo:
            if deadline is not None and time.monotonic() > deadline:
                break
            t0 = time.perf_counter()
            start = first_dev_start(t)
            st = await c.call("start_session", {"suite": t.suite, "task": t.name, **start})
            try:
                desc = await c.call("describe_scene", {"session_id": st["session_id"]})
            finally:
                await c.call("end_session", {"session_id": st["session_id"]})
            entry = {"suite": t.suite, "task": t.name, "start": start, "instruction": st["instruction"],
                     "objects": list(st.get("objects") or []), "description": desc, "fingerprint": fingerprint(t),
                     "seconds": round(time.perf_counter() - t0, 1)}
            _path(t).write_text(json.dumps(entry, indent=1))
            out[(t.suite, t.name)] = entry
            log(f"described {t.suite}/{t.name} in {entry['seconds']} s")
    return out


def main(argv: list[str] | None = None) -> int:
    import functools

    import anyio

    ap = argparse.ArgumentParser(description="cache the scene descriptions the language benchmark grounds in")
    ap.add_argument("--suite", action="append", choices=SUITES, help="suites to describe (default: all six)")
    ap.add_argument("--minutes", type=float, default=20.0, help="stop starting new scenes after this long")
    args = ap.parse_args(argv)
    tasks = all_tasks(args.suite or SUITES)
    deadline = time.monotonic() + 60.0 * args.minutes
    done = anyio.run(functools.partial(describe_tasks, tasks, deadline, log=print))
    missing = len(tasks) - len(done)
    print(f"{len(done)}/{len(tasks)} scene descriptions current; {missing} missing")
    return 0 if missing == 0 else 3


if __name__ == "__main__":
    raise SystemExit(main())
