"""Long tool calls run in the background: a job per call, polled or cancelled by its handle.

The MCP tasks extension (server/mcp_tasks.py) and the HTTP API's ``Prefer: respond-async`` (server/
http_app.py) both hand a long tool (run_policy, hold_position, execute_bridge, the evolution
validations) to this store instead of holding the request open for minutes. A job runs Tool.run
(tools/registry.py) on the store's own event loop, in a thread of its own, so it outlives the request
that created it; its record exists before the handle is returned (a poll for it always resolves).

A job belongs to the principal that created it: to anyone else it does not exist. Finished jobs are
kept for ``ttl_s`` (and at most ``keep`` of them), then forgotten; at most ``max_running`` run at once.
Cancelling a job cancels its Tool.run: the handler stops at its next cancellation check.
"""

from __future__ import annotations

import secrets
import threading
import time
from collections.abc import Callable
from concurrent.futures import CancelledError, Future
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any, Literal

import anyio.from_thread

from core.errors import CapacityExceeded, NotFound, RoboHarnessError
from tools.context import ToolContext
from tools.registry import Tool, ToolOutput

JobStatus = Literal["working", "completed", "failed", "cancelled"]
POLL_INTERVAL_MS = 500
TERMINAL: tuple[JobStatus, ...] = ("completed", "failed", "cancelled")


class UnknownJob(NotFound):
    kind = "job"


@dataclass
class Job:
    job_id: str
    owner: str
    tool: str
    created_at: float
    updated_at: float
    ttl_s: float
    status: JobStatus = "working"
    message: str | None = None  # the latest progress message
    progress: float | None = None
    total: float | None = None
    output: ToolOutput | None = None
    error: RoboHarnessError | None = None
    _future: Future[ToolOutput] | None = field(default=None, repr=False)

    def snapshot(self) -> dict[str, Any]:
        """The job as a client sees it (the same keys for MCP tasks and the HTTP job resource)."""
        return {"job_id": self.job_id, "tool": self.tool, "status": self.status, "status_message": self.message,
                "progress": self.progress, "total": self.total, "created_at": iso(self.created_at),
                "last_updated_at": iso(self.updated_at), "ttl_ms": int(self.ttl_s * 1000),
                "poll_interval_ms": POLL_INTERVAL_MS}


def iso(t: float) -> str:
    return datetime.fromtimestamp(t, UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


class JobStore:
    def __init__(self, context: ToolContext, *, ttl_s: float = 3600.0, keep: int = 256, max_running: int = 16,
                 clock: Callable[[], float] = time.time):
        self.context = context
        self.ttl_s, self.keep, self.max_running = ttl_s, keep, max_running
        self._clock = clock
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()
        self._portal: anyio.from_thread.BlockingPortal | None = None
        self._portal_cm: AbstractContextManager[anyio.from_thread.BlockingPortal] | None = None

    def _loop(self) -> anyio.from_thread.BlockingPortal:
        """The store's own event loop (a thread), started by the first job."""
        with self._lock:
            if self._portal is None:
                self._portal_cm = anyio.from_thread.start_blocking_portal()
                self._portal = self._portal_cm.__enter__()
            return self._portal

    def submit(self, tool: Tool, arguments: Any, owner: str) -> Job:
        """Validate the arguments now (a bad field is the caller's error at once, not a failed job), then
        start the call in the background; the job is recorded before this returns."""
        tool.validate(arguments)
        now = self._clock()
        job = Job(secrets.token_hex(16), owner, tool.name, now, now, self.ttl_s)
        with self._lock:
            self._forget_expired(now)
            running = sum(1 for j in self._jobs.values() if j.status == "working")
            if running >= self.max_running:
                raise CapacityExceeded(f"{running} long tool calls are already running in the background; wait "
                                       "for one to finish or cancel one", details={"max_running": self.max_running})
            self._jobs[job.job_id] = job
        portal = self._loop()

        async def progress(done: float, total: float | None, message: str | None) -> None:
            with self._lock:
                job.progress, job.total, job.message, job.updated_at = done, total, message, self._clock()

        async def run() -> ToolOutput:
            return await tool.run(arguments, self.context, progress=progress, principal=owner)

        future = portal.start_task_soon(run)
        job._future = future
        future.add_done_callback(lambda f: self._finish(job, f))
        return job

    def _finish(self, job: Job, future: Future[ToolOutput]) -> None:
        with self._lock:
            job.updated_at = self._clock()
            try:
                job.output = future.result()
                job.status = "completed"
            except CancelledError:
                job.status, job.message = "cancelled", "cancelled by the client"
            except RoboHarnessError as exc:  # a tool error is a completed call with an error result
                job.error, job.status = exc, "completed"
            except BaseException as exc:  # noqa: BLE001 - Tool.run maps crashes; anything else is the store's
                job.error, job.status = RoboHarnessError(f"the job failed: {type(exc).__name__}"), "failed"

    def get(self, job_id: str, owner: str) -> Job:
        with self._lock:
            self._forget_expired(self._clock())
            job = self._jobs.get(job_id)
            if job is None or job.owner != owner:
                # No listing of the jobs there are: they belong to other clients too.
                raise UnknownJob(job_id, (), field="job_id", hint="jobs are forgotten an hour after they end")
            return job

    def cancel(self, job_id: str, owner: str) -> Job:
        """Ask a job to stop (eventually consistent: a job that finished meanwhile keeps its result)."""
        job = self.get(job_id, owner)
        if job._future is not None and job.status == "working":
            job._future.cancel()
        return job

    def _forget_expired(self, now: float) -> None:
        done = [j for j in self._jobs.values() if j.status in TERMINAL]
        for j in done:
            if now - j.updated_at > j.ttl_s:
                del self._jobs[j.job_id]
        done = sorted((j for j in self._jobs.values() if j.status in TERMINAL), key=lambda j: j.updated_at)
        for j in done[:max(0, len(done) - self.keep)]:
            del self._jobs[j.job_id]

    def __len__(self) -> int:
        with self._lock:
            return len(self._jobs)

    def close(self) -> None:
        """Cancel running jobs and stop the loop (the server is shutting down)."""
        with self._lock:
            futures = [j._future for j in self._jobs.values() if j._future is not None and j.status == "working"]
            cm, self._portal, self._portal_cm = self._portal_cm, None, None
        for f in futures:
            f.cancel()
        if cm is not None:
            cm.__exit__(None, None, None)
