"""Live episode sessions, by id: each owns one simulator, so the server caps how many live at once.

Why the shape: a LIBERO env costs 3-18 s and ~2 GB to create, so the manager (1) refuses a new
session with a clear `CapacityExceeded` when full instead of swapping the machine to death, (2) frees
idle sessions after ``idle_timeout_s`` (lazily on every call, and from a reaper thread the server
starts), and (3) gives each session a lock so two tool calls never step the same simulator at once.
Creation happens outside the manager lock (it is slow); a reserved slot keeps the cap exact.

Sessions belong to the client that started them (``owner``: the principal of the call, see
tools/context.py): their ids are server-minted and unguessable, and to anyone else a session, its id
in an error, a listing or a completion does not exist. ``view(owner)`` is what a tool call sees.
Suites and tasks resolve through the suite registry (sim/suites.py) only.
"""

from __future__ import annotations

import secrets
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

from core.errors import CapacityExceeded, InvalidInput, InvalidState, UnknownSession
from sim.port import SimSession
from sim.recorded import FILM_SIZE, RecordedSession
from sim.scene_pool import SCENES
from sim.session import create_session
from sim.suites import SuiteRegistry, default_suites
from sim.types import PERTURBATION_CATEGORIES, Perturbation, TaskSpec
from tools.context import ANYONE


class SessionBackend(Protocol):
    """What builds the simulator of a session (LIBERO for the registry's suites, a kinematic fake in tests)."""

    def create(self, task: TaskSpec, seed: int, init_state: int | None, perturbation: Perturbation | None,
               session_id: str) -> SimSession: ...


class TaskSource(Protocol):
    """A backend that also brings its own suite's tasks (the fake suite)."""

    def list_tasks(self, suite: str) -> list[TaskSpec]: ...

    def create(self, task: TaskSpec, seed: int, init_state: int | None, perturbation: Perturbation | None,
               session_id: str) -> SimSession: ...


class LiberoBackend:
    """LIBERO scenes (sim.session) for every task of the suite registry."""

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
                 libero: SessionBackend | None = None, suites: SuiteRegistry | None = None):
        if max_sessions < 1:
            raise ValueError("max_sessions must be at least 1")
        self.max_sessions = max_sessions
        self.idle_timeout_s = idle_timeout_s
        self.busy_wait_s = busy_wait_s
        self.suites = suites if suites is not None else default_suites()
        self._clock = clock
        self._lock = threading.Lock()
        self._live: dict[str, LiveSession] = {}
        # Who started each session, live or ended: a session's id, frames and status belong to them only.
        self._owners: dict[str, str] = {}
        self._reserved = 0
        self._backends: dict[str, SessionBackend] = {}
        self._libero = libero if libero is not None else LiberoBackend()
        self._listeners: list[Callable[[str, str], None]] = []
        self._reaper: threading.Thread | None = None
        self._stop = threading.Event()

    # -- suites and tasks (the suite registry is the one door) ------------------------------------
    def register_backend(self, suite: str, backend: TaskSource) -> None:
        """A suite whose tasks and simulators come from ``backend`` (the fake suite of tests and demos)."""
        self.suites = self.suites.extended(suite, lambda: backend.list_tasks(suite), source="test")
        self._backends[suite] = backend

    def list_suites(self) -> list[str]:
        return sorted(self.suites.names())

    def list_tasks(self, suite: str) -> list[TaskSpec]:
        return self.suites.tasks(suite)

    def cached_tasks(self, suite: str) -> list[TaskSpec] | None:
        """The suite's tasks if already listed, else None: never touches the disk (a tool's fast path)."""
        return self.suites.cached_tasks(suite)

    def get_task(self, suite: str, task: str | int) -> TaskSpec:
        return self.suites.task(suite, task)

    def open_sim(self, task: TaskSpec, seed: int = 0, perturbation: Perturbation | None = None) -> SimSession:
        """A simulator of a registry task that is no live session (a validation's private scene)."""
        return self._backends.get(task.suite, self._libero).create(task, seed, None, perturbation,
                                                                   f"validation-{new_session_id()[:12]}")

    # -- lifecycle --------------------------------------------------------------------------------
    def on_change(self, listener: Callable[[str, str], None]) -> None:
        """``listener(session_id, event)`` after create / step / close / expire (for resource updates)."""
        self._listeners.append(listener)

    def notify(self, session_id: str, event: str) -> None:
        for listener in list(self._listeners):
            listener(session_id, event)

    def create(self, suite: str, task: str | int, *, seed: int = 0, init_state: int | None = None,
               perturbation: Perturbation | None = None, instruction: str | None = None,
               record: dict[str, int] | None = None, owner: str = ANYONE) -> LiveSession:
        if perturbation is not None and perturbation.category not in PERTURBATION_CATEGORIES:
            raise InvalidInput(f"unknown perturbation category {perturbation.category!r}; one of "
                               f"{PERTURBATION_CATEGORIES}", field="perturbation.category")
        spec = self.get_task(suite, task)
        if instruction:
            # A free instruction in the task's scene: the scene (and its BDDL goal) stay the task's.
            spec = replace(spec, instruction=instruction)
        self.expire_idle()
        sid = new_session_id()
        with self._lock:
            if len(self._live) + self._reserved >= self.max_sessions:
                own = self._ids_of(owner)
                raise CapacityExceeded(
                    f"the server already holds {len(self._live) + self._reserved} of {self.max_sessions} live "
                    f"sessions (each owns a simulator); end one of yours with end_session (yours: "
                    f"{', '.join(own) or 'none'}) or wait for idle ones to expire after "
                    f"{self.idle_timeout_s:.0f} s",
                    details={"max_sessions": self.max_sessions, "live": own},
                )
            self._reserved += 1
        try:
            sim = self._backends.get(spec.suite, self._libero).create(spec, seed, init_state, perturbation, sid)
            if record:
                try:
                    sim = RecordedSession(sim, every=record.get("every", 2), size=record.get("size", FILM_SIZE))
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
            self._owners[sid] = owner
        self.notify(sid, "created")
        return live

    def _ids_of(self, owner: str) -> list[str]:
        """Live ids ``owner`` may see (call with the lock held)."""
        return sorted(sid for sid in self._live if owner == ANYONE or self._owners.get(sid) == owner)

    def owner_of(self, session_id: str) -> str | None:
        """Who started the session (live or ended), None if this server never started it."""
        with self._lock:
            return self._owners.get(session_id)

    def get(self, session_id: str, owner: str = ANYONE) -> LiveSession:
        self.expire_idle()
        with self._lock:
            live = self._live.get(session_id)
            if live is None or not (owner == ANYONE or self._owners.get(session_id) == owner):
                # Another client's session reads exactly as one that does not exist.
                raise UnknownSession(session_id, self._ids_of(owner), field="session_id",
                                     hint="sessions end with end_session or expire when idle")
            live.last_used = self._clock()
            return live

    @contextmanager
    def use(self, session_id: str, purpose: str = "a tool call", owner: str = ANYONE) -> Iterator[LiveSession]:
        """Exclusive use of one session's simulator for the duration of a tool call."""
        live = self.get(session_id, owner)
        if not live.lock.acquire(timeout=self.busy_wait_s):
            raise InvalidState(f"session {session_id} is busy with {live.busy_with or 'another call'}; "
                               f"retry when it finishes", field="session_id")
        try:
            with self._lock:
                if self._live.get(session_id) is not live:  # ended while we waited
                    raise UnknownSession(session_id, self._ids_of(owner), field="session_id")
            live.busy_with = purpose
            yield live
        finally:
            live.busy_with = None
            live.last_used = self._clock()
            live.lock.release()

    def close(self, session_id: str, owner: str = ANYONE) -> LiveSession:
        live = self.get(session_id, owner)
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

    def live_ids(self, owner: str = ANYONE) -> list[str]:
        with self._lock:
            return self._ids_of(owner)

    def sessions(self) -> list[tuple[str, LiveSession]]:
        """(owner, session) for every live session: the admin listing, never a client's."""
        with self._lock:
            return [(self._owners.get(sid, ANYONE), live) for sid, live in sorted(self._live.items())]

    def view(self, owner: str) -> OwnedSessions:
        """This manager as ``owner`` sees it: only the sessions they started exist."""
        return OwnedSessions(self, owner)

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


class OwnedSessions:
    """The session manager narrowed to one client (what a tool call's context hands its handler)."""

    def __init__(self, manager: SessionManager, owner: str):
        self.manager = manager
        self.owner = owner
        self.suites = manager.suites

    def list_suites(self) -> list[str]:
        return self.manager.list_suites()

    def list_tasks(self, suite: str) -> list[TaskSpec]:
        return self.manager.list_tasks(suite)

    def cached_tasks(self, suite: str) -> list[TaskSpec] | None:
        return self.manager.cached_tasks(suite)

    def get_task(self, suite: str, task: str | int) -> TaskSpec:
        return self.manager.get_task(suite, task)

    def open_sim(self, task: TaskSpec, seed: int = 0, perturbation: Perturbation | None = None) -> SimSession:
        return self.manager.open_sim(task, seed, perturbation)

    def create(self, suite: str, task: str | int, **kwargs: Any) -> LiveSession:
        return self.manager.create(suite, task, owner=self.owner, **kwargs)

    def get(self, session_id: str) -> LiveSession:
        return self.manager.get(session_id, self.owner)

    def use(self, session_id: str, purpose: str = "a tool call") -> AbstractContextManager[LiveSession]:
        return self.manager.use(session_id, purpose, self.owner)

    def close(self, session_id: str) -> LiveSession:
        return self.manager.close(session_id, self.owner)

    def live_ids(self) -> list[str]:
        return self.manager.live_ids(self.owner)

    def notify(self, session_id: str, event: str) -> None:
        self.manager.notify(session_id, event)


def new_session_id() -> str:
    """A server-minted id nobody can guess (128 random bits): holding it is what lets a client name it."""
    return secrets.token_hex(16)
