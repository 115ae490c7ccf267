"""Where independent units of work run: in this process, a local process pool, or a Ray cluster.

One interface for everything the lab runs by the hundred — evaluation episodes (lab/eval/run.py),
seed rollouts (lab/seed.py), demonstrations for training — so a run moves from a laptop to a
cluster by a flag, not a rewrite::

    from lab.executor import Resources, make_executor

    def make_demo(spec):             # module level, so the workers can import it
        ...                          # build a session, run the expert, return a TrajectoryRecord

    with make_executor("ray", address="auto", resources=Resources(cpus=1, memory_gb=3)) as ex:
        for out in ex.map(make_demo, specs, ordered=True):   # ordered: in the order of ``specs``
            store.add_trajectory(out.unwrap())               # unwrap raises TaskFailed on an error

- ``serial``: this process, one item after another (what ``--workers 1`` always was);
- ``pool``: a local pool of spawned processes (the embedded default for ``--workers N``);
- ``ray``: each item a Ray task with its resource request (CPUs, memory) stated, on the cluster at
  ``address`` ("auto", "ray://HOST:PORT") or on a local one started with ``workers`` CPUs.

Results stream back as they finish (or in submission order with ``ordered=True``). A worker process
that dies (killed, out of memory, its node gone) is retried once; if it dies again the item comes back
as an :class:`Outcome` with ``lost=True`` and the reasons, never dropped. An exception raised by the
function itself is not retried (it would raise again): it comes back as the outcome's ``error``.
Leaving the ``with`` block early — Ctrl-C included — cancels everything still queued or running.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from functools import partial
from typing import Any

from core.errors import InvalidInput, RoboHarnessError

KINDS = ("serial", "pool", "ray")
MAX_ATTEMPTS = 2  # a lost worker is retried once
# What a Ray worker must see as the driver does: hash seeds fix TAMP's plans, the rest where data lives.
FORWARDED_ENV = ("PYTHONHASHSEED", "MUJOCO_GL", "PYOPENGL_PLATFORM", "HF_HUB_OFFLINE", "TRANSFORMERS_OFFLINE",
                 "TOKENIZERS_PARALLELISM")


class TaskFailed(RoboHarnessError):
    """An item of an executor failed or was lost; the code stays the root's (internal): it is the run's
    own failure, never an answer a client acts on."""


@dataclass(frozen=True)
class Resources:
    """What one item needs. The memory default is one LIBERO environment with cameras (2.4-3.3 GB)."""

    cpus: float = 1.0
    memory_gb: float = 3.0


@dataclass
class Outcome:
    index: int  # position of the item in what was submitted
    item: Any
    value: Any = None
    error: str | None = None  # the function raised, or (with lost) why every attempt's worker died
    lost: bool = False
    attempts: int = 1
    first_loss: str | None = None  # why the first attempt's worker died, when the item was retried
    run_s: float = 0.0  # seconds inside the function, measured in the worker
    wall_s: float = 0.0  # seconds from (the last) submission to the result's arrival

    def unwrap(self) -> Any:
        if self.error is not None:
            raise TaskFailed(f"item {self.index} {'was lost' if self.lost else 'failed'}: {self.error}",
                             details={"index": self.index, "attempts": self.attempts, "lost": self.lost})
        return self.value


def timed_call(fn: Callable[[Any], Any], item: Any) -> tuple[Any, float]:
    """What a worker runs: the function and the seconds it took (the executor's overhead is the rest)."""
    t0 = time.perf_counter()
    return fn(item), time.perf_counter() - t0


def describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}".strip()[:2000]


class _Ledger:
    """One map call's attempts and first losses, and the outcomes both parallel executors build from them."""

    def __init__(self, items: list[Any]) -> None:
        self.items = items
        self.attempts = [0] * len(items)
        self.first_loss: dict[int, str] = {}

    def start(self, i: int) -> None:
        self.attempts[i] += 1

    def lost(self, i: int, why: str, t0: float | None = None) -> Outcome | None:
        """None when the item gets another attempt (the caller resubmits it); else its lost outcome."""
        if self.attempts[i] < MAX_ATTEMPTS:
            self.first_loss[i] = why
            return None
        return self._outcome(i, t0, error=f"{self.first_loss.get(i)}; then {why}", lost=True)

    def failed(self, i: int, error: str, t0: float) -> Outcome:
        return self._outcome(i, t0, error=error)

    def done(self, i: int, value: Any, run_s: float, t0: float) -> Outcome:
        return self._outcome(i, t0, value=value, run_s=run_s)

    def collect(self, i: int, t0: float, result: Callable[[], tuple[Any, float]],
                lost_kinds: tuple[type[BaseException], ...], why: str) -> Outcome | None:
        """Item ``i``'s outcome from ``result()`` (what a worker's :func:`timed_call` returned, or raised)."""
        try:
            value, run_s = result()
        except lost_kinds as exc:
            return self.lost(i, f"{why} ({describe(exc)})", t0)
        except Exception as exc:
            return self.failed(i, describe(exc), t0)
        return self.done(i, value, run_s, t0)

    def _outcome(self, i: int, t0: float | None, **fields: Any) -> Outcome:
        return Outcome(i, self.items[i], attempts=self.attempts[i], first_loss=self.first_loss.get(i),
                       wall_s=0.0 if t0 is None else time.perf_counter() - t0, **fields)


class Executor:
    kind = "abstract"
    workers = 1

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any], *, ordered: bool = False) -> Iterator[Outcome]:
        """Run ``fn`` on every item; yield one :class:`Outcome` per item."""
        items = list(items)
        outcomes = self._run(fn, items)
        if not ordered:
            yield from outcomes
            return
        held: dict[int, Outcome] = {}
        nxt = 0
        for out in outcomes:
            held[out.index] = out
            while nxt in held:
                yield held.pop(nxt)
                nxt += 1

    def _run(self, fn: Callable[[Any], Any], items: list[Any]) -> Iterator[Outcome]:
        """Where the items run: each executor kind says (this process, a pool, Ray)."""
        raise NotImplementedError(f"{type(self).__name__} is an executor kind without a way to run items")

    def cancel(self) -> None:
        """Stop everything still queued or running (called when the block is left early)."""

    def close(self) -> None:
        self.cancel()

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SerialExecutor(Executor):
    kind = "serial"

    def _run(self, fn: Callable[[Any], Any], items: list[Any]) -> Iterator[Outcome]:
        for i, item in enumerate(items):
            t0 = time.perf_counter()
            try:
                value, run_s = timed_call(fn, item)
            except Exception as exc:
                yield Outcome(i, item, error=describe(exc), wall_s=time.perf_counter() - t0)
                continue
            yield Outcome(i, item, value, run_s=run_s, wall_s=time.perf_counter() - t0)


POOL_RESTARTS = 3  # fresh pools tried in a row when none can start a worker


class PoolExecutor(Executor):
    """Spawned worker processes (a fresh interpreter each: no state forked from the driver).

    When a worker dies the pool fails everything in flight, and which item killed it is unknown: each
    item that was running is charged an attempt and retried *alone* (nothing else in flight), so a
    second death is that item's own and the others are not lost with it."""

    kind = "pool"

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def _new_pool(self) -> ProcessPoolExecutor:
        import multiprocessing as mp

        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"))
        return self._pool

    def _run(self, fn: Callable[[Any], Any], items: list[Any]) -> Iterator[Outcome]:
        pool = self._pool or self._new_pool()
        ledger = _Ledger(items)
        queue = list(range(len(items)))[::-1]
        retry: list[int] = []
        running: dict[Future[Any], tuple[int, float]] = {}
        refused = 0  # pools in a row that could not take an item: a machine that cannot start workers at all
        while queue or retry or running:
            source = retry if retry else queue
            if retry:  # a retried item runs alone: wait for the others to finish first
                batch = [] if running else [retry.pop()]
            else:
                batch = [queue.pop() for _ in range(min(len(queue), self.workers - len(running)))]
            unsent = []
            for i in batch:
                try:
                    running[pool.submit(timed_call, fn, items[i])] = (i, time.perf_counter())
                    ledger.start(i)
                except (BrokenProcessPool, OSError, RuntimeError):
                    # it broke after the last results came, or cannot start a worker (a spawn that found the
                    # pool's queue handles closed: "handle is closed", seen under load): this item never ran,
                    # and the pool is replaced below
                    unsent.append(i)
            source.extend(unsent)
            refused = refused + 1 if unsent and not running else 0
            if refused > POOL_RESTARTS:
                raise RuntimeError(f"{refused} fresh worker pools in a row could not start a worker process")
            done, _ = wait(running, return_when=FIRST_COMPLETED) if running else (set(), set())
            # a pool that took nothing is replaced once what runs in it is back (a broken one fails that too)
            broken = (bool(unsent) and not running) or any(isinstance(fut.exception(), BrokenProcessPool)
                                                           for fut in done)
            for fut in done:
                i, t0 = running.pop(fut)
                out = ledger.collect(i, t0, fut.result, (BrokenProcessPool,), "worker process died")
                if out is None:
                    retry.append(i)
                else:
                    yield out
            if broken:  # everything else in flight died with the pool: charged and retried alone too
                for fut in list(running):
                    i, t0 = running.pop(fut)
                    out = ledger.lost(i, "worker process died (the pool broke while it ran)", t0)
                    if out is None:
                        retry.append(i)
                    else:
                        yield out
                self._terminate()
                pool = self._new_pool()

    def _terminate(self) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        # ProcessPoolExecutor has no public way to stop a running call: end its processes.
        processes = list((pool._processes or {}).values())  # noqa: SLF001
        pool.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            if p.is_alive():
                p.terminate()
        for p in processes:
            p.join(timeout=30)

    def cancel(self) -> None:
        self._terminate()


class RayExecutor(Executor):
    """Each item a Ray task requesting ``resources``; at most as many in flight as the cluster has
    room for, so the difference between a task's wall time and its run time is the executor's own cost."""

    kind = "ray"

    def __init__(self, address: str | None = None, *, workers: int = 2, resources: Resources | None = None,
                 max_in_flight: int | None = None) -> None:
        import ray

        self.resources = resources or Resources()
        self.started = not ray.is_initialized()
        if self.started:
            kwargs: dict[str, Any] = {"log_to_driver": False, "include_dashboard": False}
            if address:  # other machines' workers get the driver's settings through the job's runtime env
                env = {k: os.environ[k] for k in os.environ if k in FORWARDED_ENV or k.startswith("ROBOHARNESS_")}
                ray.init(address=address, runtime_env={"env_vars": env}, **kwargs)
            else:  # a local cluster of this machine, sized like the pool; its workers inherit this environment
                # Ray starts workers at nice 15, below everything else here: on a shared machine an episode
                # would then wait for every other process. The pool's workers run at normal priority.
                os.environ.setdefault("RAY_worker_niceness", "0")
                ray.init(num_cpus=workers, object_store_memory=512 * 2**20, **kwargs)
        cpus = float(ray.cluster_resources().get("CPU", workers))
        self.workers = max(1, int(cpus // max(self.resources.cpus, 1e-9)))
        self.max_in_flight = max_in_flight or self.workers
        self._pending: dict[Any, tuple[int, float]] = {}

    def _run(self, fn: Callable[[Any], Any], items: list[Any]) -> Iterator[Outcome]:
        import ray
        from ray import exceptions as rx

        lost_kinds = (rx.WorkerCrashedError, rx.NodeDiedError, rx.OutOfMemoryError, rx.LocalRayletDiedError,
                      rx.ObjectLostError)
        task = ray.remote(timed_call).options(num_cpus=self.resources.cpus, max_retries=0,
                                              memory=int(self.resources.memory_gb * 2**30))
        ledger = _Ledger(items)
        queue = list(range(len(items)))[::-1]
        while queue or self._pending:
            while queue and len(self._pending) < self.max_in_flight:
                i = queue.pop()
                ledger.start(i)
                self._pending[task.remote(fn, items[i])] = (i, time.perf_counter())
            ready, _ = ray.wait(list(self._pending), num_returns=1, timeout=1.0)
            for ref in ready:
                i, t0 = self._pending.pop(ref)
                out = ledger.collect(i, t0, partial(_ray_result, ref), lost_kinds, "worker lost")
                if out is None:
                    queue.append(i)
                else:
                    yield out

    def cancel(self) -> None:
        import ray

        refs, self._pending = list(self._pending), {}
        for ref in refs:
            ray.cancel(ref, force=True)

    def close(self) -> None:
        import ray

        self.cancel()
        if self.started and ray.is_initialized():
            ray.shutdown()


def _ray_result(ref: Any) -> tuple[Any, float]:
    """ray.get, with the function's own exception in place of Ray's wrapper around it. Any other Ray
    error (the task could not be placed, its runtime environment failed) is no worker's death: reported."""
    import ray
    from ray import exceptions as rx

    try:
        return ray.get(ref)
    except rx.RayTaskError as exc:
        if isinstance(exc.cause, Exception):
            raise exc.cause from None
        raise


def make_executor(kind: str = "pool", *, workers: int = 1, address: str | None = None,
                  resources: Resources | None = None) -> Executor:
    """``pool`` with one worker runs in this process, as ``--workers 1`` always has."""
    if kind not in KINDS:
        raise InvalidInput(f"executor must be one of {', '.join(KINDS)}, got {kind!r}", field="executor")
    if workers < 1:
        raise InvalidInput("workers must be >= 1", field="workers")
    if address is not None and kind != "ray":
        raise InvalidInput("--address names a Ray cluster: use it with --executor ray", field="address")
    if kind == "ray":
        return RayExecutor(address, workers=workers, resources=resources)
    if kind == "pool" and workers > 1:
        return PoolExecutor(workers)
    return SerialExecutor()
