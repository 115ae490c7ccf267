"""What a server loads in the background as it starts, so that no first tool call waits for it.

Measured before (issue 27): the first check_semantic_context of a server took 5-15 s (loading MiniLM),
the first check_input_quality seconds more (torch and the scene CNN), the first start_session the
LIBERO imports, the first learned-policy run MiniLM again. Everything loaded here is process-wide (one
MiniLM, one CNN, one copy of each policy's weights per process), so the warm-up runs once per process:
a second server (an evaluation worker builds one per episode) finds it done. A call that needs a model
still loading waits on the lock the load holds, never loads it twice. The data home is not opened
here: the memory store opens at its first use, under the settings of that moment.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from memory_store.encoders import default_visual_encoder, shared_text_encoder
from policies import registry
from sim.libero_setup import preload as preload_libero

log = logging.getLogger("roboharness.warm_up")


def _warm(encoder: object) -> None:
    """Load an encoder's model now; the Encoder protocol does not require it (a plugin may have nothing
    to load ahead, or load as it encodes)."""
    warm = getattr(encoder, "warm_up", None)
    if callable(warm):
        warm()


def _policies() -> None:
    for name in registry.list_policies():
        registry.preload_policy(name)


# In the order first calls need them: start_session, the semantic check, the visual checks, run_policy.
STEPS: tuple[tuple[str, Callable[[], None]], ...] = (
    ("simulator", preload_libero),
    ("text_encoder", lambda: shared_text_encoder().warm_up()),
    ("visual_encoder", lambda: _warm(default_visual_encoder())),
    ("policies", _policies),
)


class WarmUp:
    """The background load of STEPS; ``report`` says how long each took, or why it failed (a failure is
    logged and leaves that load to the first call that needs it, which then reports the error itself)."""

    def __init__(self) -> None:
        self.report: dict[str, str | float] = {}
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, name="roboharness-warm-up", daemon=True)

    def start(self) -> WarmUp:
        self._thread.start()
        return self

    def wait(self, timeout: float | None = None) -> bool:
        """Whether the warm-up finished (within ``timeout`` seconds)."""
        return self._done.wait(timeout)

    def _run(self) -> None:
        try:
            for name, step in STEPS:
                t0 = time.perf_counter()
                try:
                    step()
                except Exception as exc:  # a failed preload is the first call's to report
                    self.report[name] = f"failed: {type(exc).__name__}: {exc}"
                    log.warning("warm-up of %s failed: %s", name, exc)
                else:
                    self.report[name] = round(time.perf_counter() - t0, 3)
        finally:
            self._done.set()


_process: WarmUp | None = None
_lock = threading.Lock()


def warm_up() -> WarmUp:
    """The process's warm-up, started by the first server built in it."""
    global _process
    with _lock:
        if _process is None:
            _process = WarmUp().start()
        return _process
