"""Live episode sessions, by id: each owns one simulator, so the server caps how many live at once.

Why the shape: a LIBERO env costs 3-18 s and ~2 GB to create, so the manager (1) refuses a new
session with a clear `CapacityExceeded` when full instead of swapping the machine to death, (2) frees
idle sessions after ``idle_timeout_s`` (lazily on every call, and from a reaper thread the server
starts), and (3) gives each session a lock so two tool calls never step the same simulator at once.
Creation happens outside the manager lock (it is slow); a reserved slot keeps the cap exact.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

from core.errors import CapacityExceeded, InvalidInput, InvalidState, UnknownSession, UnknownSuite
from sim.port import SimSession
from sim.scene_pool import SCENES
from sim.session import create_session
from sim.suites import get_task, list_tasks
from sim.types import PERTURBATION_CATEGORIES, Perturbation, TaskSpec


class SessionBackend(Protocol):
    """Where sessions of some suites come from (LIBERO for the real suites, a kinematic fake in tests)."""

    def list_tasks(self, suite: str) -> list[TaskSpec]: ...

    def get_task(self, suite: str, name_or_index: str | int) -> TaskSpec: ...

    def create(self, task: TaskSpec, seed: int, init_state: int | None, perturbation: Perturbation | None,
               session_id: str) -> SimSession: ...


class LiberoBackend:
    """The sim layer's suites and sessions (sim.suites, sim.session); imported on first use."""

    def list_suites(self) -> list[str]:
        try:
            from sim.suites import list_suites
        except ModuleNotFoundError as exc:  # the sim layer is not installed in this checkout
            if exc.name != "sim.suites":
                raise
            return []
        return list(list_suites())

    def list_tasks(self, suite: str) -> list[TaskSpec]:

        return list(list_tasks(suite))

    def get_task(self, suite: str, name_or_index: str | int) -> TaskSpec:

        return get_task(suite, name_or_index)

    def create(self, task: TaskSpec, seed: int, init_state: int | None, perturbation: Perturbation | None,
               session_id: str) -> SimSession:

        # a scene a closed session of the task left is reset, not rebuilt (sim/scene_pool.py)
        return create_session(task, seed=seed, init_state=init_state, perturbation=perturbation,
                              session_id=session_id, scenes=SCENES)


@dataclass
class LiveSession:
    """One live session: the simulator plus bookkeeping the tools report (never the sim internals)."""

    session_id: str
    sim: SimSession
    task: TaskSpec
    instruction: str
    seed: int
    init_state: int | None
    perturbation: Perturbation | None
    created_at: float
    last_used: float
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    busy_with: str | None = None
    frames: int = 0  # images stored as resources so far
    steps: int = 0  # simulator steps taken through tools
    # subtask predicates run_policy reported achieved, in order, while they still hold (what a later
    # rollout can undo: run_policy says so)
    achieved: list[str] = field(default_factory=list)

    def info(self) -> dict[str, Any]:
        return {
            "session_id": self.session_id,
            "suite": self.task.suite,
            "task": self.task.name,
            "instruction": self.instruction,
            "seed": self.seed,
            "init_state": self.init_state,
            "perturbation": self.perturbation.to_dict() if self.perturbation else None,
            "steps": self.steps,
            "busy_with": self.busy_with,
        }


class SessionManager:
    def __init__(self, max_sessions: int = 4, idle_timeout_s: float = 900.0, *,
                 busy_wait_s: float = 30.0, clock: Callable[[], float] = time.monotonic,
                 libero: Any | None = None):
        if max_sessions < 1:
            raise ValueError("max_sessions must be at least 1")
        self.max_sessions = max_sessions
        self.idle_timeout_s = idle_timeout_s
        self.busy_wait_s = busy_wait_s
        self._clock = clock
        self._lock = threading.Lock()
        self._live: dict[str, LiveSession] = {}
        self._reserved = 0
        self._backends: dict[str, SessionBackend] = {}
        self._libero = libero if libero is not None else LiberoBackend()
        self._listeners: list[Callable[[str, str], None]] = []
        self._reaper: threading.Thread | None = None
        self._stop = threading.Event()
        self._suites: list[str] | None = None
        self._tasks: dict[str, tuple[TaskSpec, ...]] = {}

    # -- suites and tasks -------------------------------------------------------------------------
    def register_backend(self, suite: str, backend: SessionBackend) -> None:
        if suite in self._backends:
            raise ValueError(f"suite {suite!r} already has a backend")
        self._backends[suite] = backend
        self._suites = None

    def _backend(self, suite: str) -> SessionBackend:
        return self._backends.get(suite, self._libero)

    def list_suites(self) -> list[str]:
        # Suites are files on disk that do not change while a server runs; listing them stats many
        # BDDL files, so the answer is cached (light tools stay light).
        if self._suites is None:
            self._suites = sorted(set(self._libero.list_suites()) | set(self._backends))
        return list(self._suites)

    def _check_suite(self, suite: str) -> None:
        if suite not in self._backends:
            suites = self.list_suites()
            if suite not in suites:
                raise UnknownSuite(suite, suites, field="suite")

    def list_tasks(self, suite: str) -> list[TaskSpec]:
        if suite not in self._tasks:
            self._check_suite(suite)
            self._tasks[suite] = tuple(self._backend(suite).list_tasks(suite))
        return list(self._tasks[suite])

    def cached_tasks(self, suite: str) -> list[TaskSpec] | None:
        """The suite's tasks if already listed, else None: never touches the disk (a tool's fast path)."""
        tasks = self._tasks.get(suite)
        return None if tasks is None else list(tasks)

    def get_task(self, suite: str, task: str | int) -> TaskSpec:
        self._check_suite(suite)
        return self._backend(suite).get_task(suite, task)

    # -- lifecycle --------------------------------------------------------------------------------
    def on_change(self, listener: Callable[[str, str], None]) -> None:
        """``listener(session_id, event)`` after create / step / close / expire (for resource updates)."""
        self._listeners.append(listener)

    def notify(self, session_id: str, event: str) -> None:
        for listener in list(self._listeners):
            listener(session_id, event)

    def create(self, suite: str, task: str | int, *, seed: int = 0, init_state: int | None = None,
               perturbation: Perturbation | None = None, instruction: str | None = None,
               session_id: str | None = None, record: dict[str, int] | None = None) -> LiveSession:
        if perturbation is not None and perturbation.category not in PERTURBATION_CATEGORIES:
            raise InvalidInput(f"unknown perturbation category {perturbation.category!r}; one of "
                               f"{PERTURBATION_CATEGORIES}", field="perturbation.category")
        spec = self.get_task(suite, task)
        if instruction:
            # A free instruction in the task's scene: the scene (and its BDDL goal) stay the task's.
            spec = replace(spec, instruction=instruction)
        self.expire_idle()
        sid = session_id or uuid.uuid4().hex[:12]
        with self._lock:
            if sid in self._live:
                raise InvalidInput(f"session id {sid!r} is already live", field="session_id")
            if len(self._live) + self._reserved >= self.max_sessions:
                raise CapacityExceeded(
                    f"the server already holds {len(self._live) + self._reserved} of {self.max_sessions} live "
                    f"sessions (each owns a simulator); end one with end_session (live: "
                    f"{', '.join(sorted(self._live)) or 'none, some are being created'}) or wait for idle ones "
                    f"to expire after {self.idle_timeout_s:.0f} s",
                    details={"max_sessions": self.max_sessions, "live": sorted(self._live)},
                )
            self._reserved += 1
        try:
            sim = self._backend(suite).create(spec, seed, init_state, perturbation, sid)
            if record:
                from sim.recorded import RecordedSession

                try:
                    sim = RecordedSession(sim, every=record.get("every", 2), size=record.get("size", 128))
                except BaseException:
                    sim.close()
                    raise
        finally:
            with self._lock:
                self._reserved -= 1
        now = self._clock()
        live = LiveSession(sid, sim, spec, instruction or sim.instruction, seed, init_state, perturbation, now, now)
        with self._lock:
            self._live[sid] = live
        self.notify(sid, "created")
        return live

    def get(self, session_id: str) -> LiveSession:
        self.expire_idle()
        with self._lock:
            live = self._live.get(session_id)
            if live is None:
                raise UnknownSession(session_id, self._live, field="session_id",
                                     hint="sessions end with end_session or expire when idle")
            live.last_used = self._clock()
            return live

    @contextmanager
    def use(self, session_id: str, purpose: str = "a tool call") -> Iterator[LiveSession]:
        """Exclusive use of one session's simulator for the duration of a tool call."""
        live = self.get(session_id)
        if not live.lock.acquire(timeout=self.busy_wait_s):
            raise InvalidState(f"session {session_id} is busy with {live.busy_with or 'another call'}; "
                               f"retry when it finishes", field="session_id")
        try:
            with self._lock:
                if self._live.get(session_id) is not live:  # ended while we waited
                    raise UnknownSession(session_id, self._live, field="session_id")
            live.busy_with = purpose
            yield live
        finally:
            live.busy_with = None
            live.last_used = self._clock()
            live.lock.release()

    def close(self, session_id: str) -> LiveSession:
        live = self.get(session_id)
        if not live.lock.acquire(timeout=self.busy_wait_s):
            raise InvalidState(f"session {session_id} is busy with {live.busy_with}; cannot end it now",
                               field="session_id")
        try:
            with self._lock:
                self._live.pop(session_id, None)
            live.sim.close()
        finally:
            live.lock.release()
        self.notify(session_id, "closed")
        return live

    def live_ids(self) -> list[str]:
        with self._lock:
            return sorted(self._live)

    def __len__(self) -> int:
        with self._lock:
            return len(self._live)

    def expire_idle(self) -> list[str]:
        """Close sessions idle longer than the timeout (never one that is in use). Returns their ids."""
        now = self._clock()
        expired: list[LiveSession] = []
        with self._lock:
            for sid, live in list(self._live.items()):
                if now - live.last_used > self.idle_timeout_s and live.lock.acquire(blocking=False):
                    del self._live[sid]
                    expired.append(live)
        for live in expired:
            try:
                live.sim.close()
            finally:
                live.lock.release()
            self.notify(live.session_id, "expired")
        return [live.session_id for live in expired]

    def close_all(self) -> None:
        self.stop_reaper()
        with self._lock:
            lives = list(self._live.values())
            self._live.clear()
        for live in lives:
            live.sim.close()

    # -- reaper -----------------------------------------------------------------------------------
    def start_reaper(self, interval_s: float | None = None) -> None:
        """A daemon thread that expires idle sessions even when no call arrives."""
        if self._reaper is not None:
            return
        interval = interval_s if interval_s is not None else max(1.0, min(60.0, self.idle_timeout_s / 4))
        self._stop.clear()

        def loop() -> None:
            while not self._stop.wait(interval):
                self.expire_idle()

        self._reaper = threading.Thread(target=loop, name="session-reaper", daemon=True)
        self._reaper.start()

    def stop_reaper(self) -> None:
        if self._reaper is not None:
            self._stop.set()
            self._reaper.join(timeout=5)
            self._reaper = None
