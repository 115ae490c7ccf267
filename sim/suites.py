"""Task suites by name, behind one registry: the only door through which a suite and a task named by
a client become a TaskSpec (start_session and every evolution validation spec go through it).

    libero_goal, libero_10, libero_90, libero_spatial, libero_object   LIBERO's benchmark suites
    roboharness_lh                                                      the paper's long-horizon classes
    <user suites>                                                       BDDL files registered by the user

A client names a suite and a task (name or index), never a file: a path given as a task is just an
unknown task name, and no error says whether such a file exists. Files enter only through trusted
code: the suites shipped here, and user suites read from the data home (``user_suites_dir()``, where
the command line puts them) by :func:`register_user_suites` at server start-up.

LIBERO is imported lazily (it is heavy and must be prepared by ``ensure_libero()`` first).
"""

from __future__ import annotations

import contextlib
import io
import os
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import InvalidInput, UnknownSuite, UnknownTask
from core.paths import data_home, validate_name
from sim.lh_suite import LH_SUITE, lh_tasks
from sim.libero_setup import ensure_libero
from sim.types import TaskSpec

LIBERO_SUITES: tuple[str, ...] = ("libero_goal", "libero_10", "libero_90", "libero_spatial", "libero_object")
# LIBERO's four standard suites, in the order the published tables list them (libero_90 is apart)
STANDARD_SUITES: tuple[str, ...] = ("libero_spatial", "libero_object", "libero_goal", "libero_10")
# LIBERO's step caps per suite, as its protocol runs a policy on a whole task (openpi
# examples/libero/main.py, 20 Hz control)
LIBERO_STEP_CAPS: dict[str, int] = {"libero_spatial": 220, "libero_object": 280, "libero_goal": 300, "libero_10": 520,
                                    "libero_90": 400}
SOURCES = ("libero", "roboharness", "user", "test")


@dataclass(frozen=True)
class _Suite:
    name: str
    load: Callable[[], Iterable[TaskSpec]]
    source: str


class SuiteRegistry:
    """Suites by name, each a loader of its tasks (called once, on first use, then cached)."""

    def __init__(self, suites: Iterable[_Suite] = ()):
        self._suites: dict[str, _Suite] = {}
        self._tasks: dict[str, tuple[TaskSpec, ...]] = {}
        self._lock = threading.Lock()
        for s in suites:
            self._add(s)

    def register(self, name: str, load: Callable[[], Iterable[TaskSpec]], *, source: str = "user") -> None:
        """Add a suite; its tasks come from ``load()`` (trusted code: a loader may read files)."""
        self._add(_Suite(validate_name(name, "suite"), load, source))

    def extended(self, name: str, load: Callable[[], Iterable[TaskSpec]], *, source: str) -> SuiteRegistry:
        """A new registry with one more suite (this one is left as it is: other servers share it)."""
        out = SuiteRegistry(self._suites.values())
        out.register(name, load, source=source)
        return out

    def _add(self, suite: _Suite) -> None:
        if suite.source not in SOURCES:
            raise ValueError(f"suite {suite.name!r}: unknown source {suite.source!r}; one of {SOURCES}")
        if suite.name in self._suites:
            raise ValueError(f"suite {suite.name!r} is already registered")
        self._suites[suite.name] = suite

    def names(self) -> list[str]:
        return list(self._suites)

    def source(self, suite: str) -> str:
        return self._get(suite).source

    def _get(self, suite: str) -> _Suite:
        try:
            return self._suites[suite]
        except KeyError:
            raise UnknownSuite(suite, self._suites, field="suite") from None

    def tasks(self, suite: str) -> list[TaskSpec]:
        """Every task of a suite, in the suite's own order (its ``index``)."""
        entry = self._get(suite)
        with self._lock:
            cached = self._tasks.get(suite)
        if cached is None:
            cached = tuple(entry.load())
            with self._lock:
                self._tasks.setdefault(suite, cached)
        return list(cached)

    def cached_tasks(self, suite: str) -> list[TaskSpec] | None:
        """The suite's tasks if already loaded, else None: never touches the disk (a tool's fast path)."""
        with self._lock:
            cached = self._tasks.get(suite)
        return None if cached is None else list(cached)

    def task(self, suite: str, name_or_index: str | int) -> TaskSpec:
        """One task by name or index (a string of digits is an index)."""
        tasks = self.tasks(suite)
        if isinstance(name_or_index, bool):
            raise InvalidInput("task must be a name or an index", field="task")
        if isinstance(name_or_index, str) and name_or_index.isdigit():
            name_or_index = int(name_or_index)
        if isinstance(name_or_index, int):
            if not 0 <= name_or_index < len(tasks):
                raise InvalidInput(f"task index {name_or_index} out of range [0, {len(tasks)}) for {suite}",
                                   field="task")
            return tasks[name_or_index]
        for t in tasks:
            if t.name == name_or_index:
                return t
        raise UnknownTask(name_or_index, [t.name for t in tasks], field="task", hint=f"suite {suite}")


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


def _libero_loader(suite: str) -> Callable[[], Iterable[TaskSpec]]:
    return lambda: _libero_tasks(suite)


@cache
def default_suites() -> SuiteRegistry:
    """The suites this installation ships: LIBERO's five and ``roboharness_lh``."""
    registry = SuiteRegistry()
    for suite in LIBERO_SUITES:
        registry.register(suite, _libero_loader(suite), source="libero")
    registry.register(LH_SUITE, lh_tasks, source="roboharness")
    return registry


def user_suites_dir() -> Path:
    """Where user suites live: one folder per suite, one BDDL problem file per task."""
    return data_home() / "suites"


def register_user_suites(registry: SuiteRegistry, root: Path | None = None) -> SuiteRegistry:
    """A registry with every user suite under ``root`` (default ``user_suites_dir()``) added; a folder whose
    name clashes with a shipped suite, or is not a plain name, is skipped."""
    root = root if root is not None else user_suites_dir()
    if not root.is_dir():
        return registry
    out = registry
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        name = folder.name
        try:
            validate_name(name, "suite")
        except InvalidInput:
            continue
        if name in out.names():
            continue
        out = out.extended(name, _bddl_folder_loader(name, folder), source="user")
    return out


def _bddl_folder_loader(suite: str, folder: Path) -> Callable[[], Iterable[TaskSpec]]:
    def load() -> list[TaskSpec]:
        files = sorted(folder.glob("*.bddl"))
        return [task_from_bddl(str(p), suite=suite, index=i) for i, p in enumerate(files)]

    return load


def installed_suites() -> SuiteRegistry:
    """The shipped suites, then the user suites of the data home as they are now (``roboharness tasks
    add`` writes them: read afresh on each call, so a task added since is found)."""
    return register_user_suites(default_suites())


def list_suites() -> list[str]:
    """Names of the shipped suites, then the user suites."""
    return installed_suites().names()


def list_tasks(suite: str) -> list[TaskSpec]:
    """Every task of a suite, in the suite's own order (its ``index``)."""
    return installed_suites().tasks(suite)


def get_task(suite: str, name_or_index: str | int) -> TaskSpec:
    """One task of a suite by name or index."""
    return installed_suites().task(suite, name_or_index)


def task_from_bddl(path: str, *, suite: str = "bddl", index: int = 0) -> TaskSpec:
    """A task from a BDDL problem file (its instruction is the file's :language). Trusted callers only
    (suite loaders, the lab): its errors name the path, which a client must never learn about."""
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
    return TaskSpec(suite=suite, name=p.stem, instruction=info["language_instruction"],
                    bddl_path=str(p.resolve()), index=index)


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
