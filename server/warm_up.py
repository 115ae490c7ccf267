"""What a server loads in the background as it starts, so that no first tool call waits for it.

Measured before (issue 27): the first check_semantic_context of a server took 5-15 s (loading MiniLM,
then embedding every card's language), the first check_input_quality seconds more (torch and the scene
CNN), the first start_session the LIBERO imports, the first learned-policy run MiniLM again, the first
policy_statistics the vector index library. Everything loaded here is process-wide (one MiniLM, one
CNN, one copy of each policy's weights per process), so the warm-up runs once per process: a second
server (an evaluation worker builds one per episode) finds it done. A call that needs a model still
loading waits on the lock the load holds, never loads it twice. The data home is not opened here: the
memory store opens at its first use, under the settings of that moment.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from memory_store import index as memory_index
from memory_store.encoders import default_visual_encoder, shared_text_encoder
from policies import registry
from policies.cards import POLICY_CARDS_DIR, load_card
from sim.libero_setup import preload as preload_libero
from tools.understanding.context import card_texts

log = logging.getLogger("roboharness.warm_up")


def _warm(encoder: object) -> None:
    """Load an encoder's model now; the Encoder protocol does not require it (a plugin may have nothing
    to load ahead, or load as it encodes)."""
    warm = getattr(encoder, "warm_up", None)
    if callable(warm):
        warm()


def _card_language() -> None:
    """Embed the language of the shipped policy cards, which the first semantic check compares every
    instruction against (seconds of MiniLM on a CPU). The data home's cards are read at that call, not
    here; those still as shipped find their embeddings in the encoder's cache."""
    texts = [t for path in sorted(POLICY_CARDS_DIR.glob("*.md")) for t in card_texts(load_card(path))]
    shared_text_encoder().encode(texts)


def _policies() -> None:
    for name in registry.list_policies():
        registry.preload_policy(name)


# In the order first calls need them: start_session, the memory (policy_statistics), the semantic check, the
# visual checks, run_policy.
STEPS: tuple[tuple[str, Callable[[], None]], ...] = (
    ("simulator", preload_libero),
    ("memory_index", memory_index.preload),
    ("text_encoder", lambda: shared_text_encoder().warm_up()),
    ("card_language", _card_language),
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
