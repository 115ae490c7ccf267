"""Task suites by name: LIBERO's five benchmark suites, our long-horizon ``roboharness_lh``, the user
suites registered with ``roboharness tasks add``, and tasks read straight from a BDDL file.

LIBERO is imported lazily (it is heavy and must be prepared by ``ensure_libero()`` first). The
``roboharness_lh`` suite comes from ``sim.lh_suite.lh_tasks()``; while that module is missing the
suite is simply not listed.
"""

from __future__ import annotations

import contextlib
import io
import os
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import InvalidInput, UnknownSuite, UnknownTask
from sim.libero_setup import ensure_libero
from sim.types import TaskSpec
from sim.user_tasks import user_suites, user_tasks

LIBERO_SUITES: tuple[str, ...] = ("libero_goal", "libero_10", "libero_90", "libero_spatial", "libero_object")
LH_SUITE = "roboharness_lh"
BDDL_SUITE = "bddl"  # pseudo-suite: the task name is a path to a BDDL file


def _lh_tasks() -> list[TaskSpec] | None:
    """The colleague-owned long-horizon suite, or None while it does not exist yet."""
    try:
        from sim.lh_suite import lh_tasks
    except ImportError:
        return None
    return list(lh_tasks())


def list_suites() -> list[str]:
    """Names of the suites that can be listed here (``roboharness_lh`` only once it exists), then the
    user suites registered with ``roboharness tasks add`` (sim/user_tasks.py)."""
    suites = list(LIBERO_SUITES)
    if _lh_tasks() is not None:
        suites.append(LH_SUITE)
    return suites + user_suites()


@cache
def _libero_benchmark(suite: str) -> Any:
    ensure_libero()
    with contextlib.redirect_stdout(io.StringIO()):  # LIBERO prints its task order on construction
        from libero.libero import benchmark

        return benchmark.get_benchmark_dict()[suite]()


@cache
def _libero_tasks(suite: str) -> tuple[TaskSpec, ...]:
    ensure_libero()
    from libero.libero import get_libero_path

    bench = _libero_benchmark(suite)
    root = Path(get_libero_path("bddl_files"))
    out = []
    for i in range(bench.n_tasks):
        t = bench.get_task(i)
        out.append(TaskSpec(suite=suite, name=t.name, instruction=t.language,
                            bddl_path=str(root / t.problem_folder / t.bddl_file), index=i))
    return tuple(out)


def list_tasks(suite: str) -> list[TaskSpec]:
    """Every task of a suite, in the suite's own order (its ``index``)."""
    if suite in LIBERO_SUITES:
        return list(_libero_tasks(suite))
    if suite == LH_SUITE:
        lh = _lh_tasks()
        if lh is not None:
            return lh
    if suite in user_suites():
        return user_tasks(suite)
    raise UnknownSuite(suite, list_suites(), field="suite")


def get_task(suite: str, name_or_index: str | int) -> TaskSpec:
    """One task by name or index; ``suite="bddl"`` reads a BDDL file from a path (Python callers only: the
    server lists no such suite, so a client names registered tasks and never passes a path)."""
    if suite == BDDL_SUITE:
        return task_from_bddl(str(name_or_index))
    tasks = list_tasks(suite)
    if isinstance(name_or_index, bool):
        raise InvalidInput("task must be a name or an index", field="task")
    if isinstance(name_or_index, int):
        if not 0 <= name_or_index < len(tasks):
            raise InvalidInput(f"task index {name_or_index} out of range [0, {len(tasks)}) for {suite}",
                               field="task")
        return tasks[name_or_index]
    for t in tasks:
        if t.name == name_or_index:
            return t
    if name_or_index.isdigit():
        return get_task(suite, int(name_or_index))
    raise UnknownTask(name_or_index, [t.name for t in tasks], field="task", hint=f"suite {suite}")


def task_from_bddl(path: str) -> TaskSpec:
    """A task from an arbitrary BDDL problem file (its instruction is the file's :language)."""
    p = Path(path).expanduser()
    if not p.is_file():
        raise InvalidInput(f"BDDL file {path!r} does not exist", field="bddl_path")
    ensure_libero()
    from libero.libero.envs.bddl_utils import get_problem_info

    try:
        info = get_problem_info(str(p))
    except Exception as exc:  # LIBERO's tokenizer raises bare exceptions on malformed files
        raise InvalidInput(f"cannot parse BDDL file {path!r}: {exc}", field="bddl_path") from exc
    if info["problem_name"] == "unknown":
        raise InvalidInput(f"{path!r} is not a BDDL problem (no (problem ...))", field="bddl_path")
    return TaskSpec(suite=BDDL_SUITE, name=p.stem, instruction=info["language_instruction"],
                    bddl_path=str(p.resolve()))


def init_states(task: TaskSpec) -> np.ndarray | None:
    """LIBERO's fixed initial states of a task (50 × state dim), or None for tasks without them."""
    if task.suite not in LIBERO_SUITES:
        return None
    # LIBERO reads its config file on every path lookup; the cached benchmark object below does not
    # re-run the set-up, and a data home removed since (a test's temporary one) took the file with it
    ensure_libero()
    bench = _libero_benchmark(task.suite)
    if not os.path.exists(task.bddl_path):
        return None
    with contextlib.redirect_stdout(io.StringIO()):
        return np.asarray(bench.get_task_init_states(task.index))
