"""The one split between development and test, for every suite.

    LIBERO tasks:                 fixed initial states 0-24 are ``dev``, 25-49 are ``test``.
    Sampled suites (roboharness_lh, user tasks): seeds 0-999 are ``dev``, 1000 and up are ``test``.

Everything that learns or is tuned (memory seeding, demonstrations for training, card rows and
statistics shipped with the project, evolution's validation episodes, benchmarks whose figures feed a
card or a default) draws from ``dev`` only; reported results come from ``test``. Callers ask this
module which starts belong to a split instead of writing ranges of their own, so one change here moves
every consumer and a test can prove from the plans themselves that nothing tuned touches ``test``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Literal

from core.errors import InvalidInput

Split = Literal["dev", "test"]
SPLITS: tuple[Split, ...] = ("dev", "test")

LIBERO_INIT_STATES = 50  # LIBERO ships 50 fixed initial states per task
LIBERO_DEV_STATES: range = range(0, 25)
LIBERO_TEST_STATES: range = range(25, LIBERO_INIT_STATES)
SAMPLED_TEST_START = 1000  # sampled suites: seeds below are dev, from here on test


def validate_split(split: str, field: str = "split") -> Split:
    if split not in SPLITS:
        raise InvalidInput(f"{field} must be one of {', '.join(SPLITS)}; got {split!r}", field=field)
    return split  # type: ignore[return-value]


def init_state_split(init_state: int) -> Split:
    """The split a LIBERO fixed initial state belongs to."""
    if not 0 <= init_state < LIBERO_INIT_STATES:
        raise InvalidInput(f"init_state must be in [0, {LIBERO_INIT_STATES}); got {init_state}", field="init_state")
    return "dev" if init_state in LIBERO_DEV_STATES else "test"


def seed_split(seed: int) -> Split:
    """The split a sampled-suite seed belongs to."""
    if seed < 0:
        raise InvalidInput(f"seed must be >= 0; got {seed}", field="seed")
    return "dev" if seed < SAMPLED_TEST_START else "test"


def libero_states(split: Split, n: int | None = None, start: int = 0) -> list[int]:
    """The first ``n`` (default all) fixed initial states of ``split``, from its ``start``-th one on."""
    states = LIBERO_DEV_STATES if validate_split(split) == "dev" else LIBERO_TEST_STATES
    chosen = list(states)[start:] if n is None else list(states)[start:start + n]
    if n is not None and len(chosen) < n:
        raise InvalidInput(f"the {split} split has {len(states)} initial states per task; asked for {n} "
                           f"from its {start}-th on", field="episodes")
    return chosen


def sampled_seeds(split: Split, n: int, start: int = 0) -> list[int]:
    """``n`` seeds of ``split`` for a sampled suite, the ``start``-th of the split first."""
    base = 0 if validate_split(split) == "dev" else SAMPLED_TEST_START
    seeds = [base + start + k for k in range(n)]
    if split == "dev" and seeds and seeds[-1] >= SAMPLED_TEST_START:
        raise InvalidInput(f"the dev split has seeds 0-{SAMPLED_TEST_START - 1}; asked for {n} from {start}",
                           field="episodes")
    return seeds


def start_split(seed: int, init_state: int | None) -> Split:
    """The split of one episode start: its fixed initial state's where it has one (a LIBERO task reset
    to a stored state; its seed then only draws noise), else its seed's (a layout sampled by seed)."""
    return init_state_split(init_state) if init_state is not None else seed_split(seed)


def assert_dev_starts(starts: Iterable[tuple[int, int | None]], what: str) -> None:
    """Raise unless every ``(seed, init_state)`` start is dev: the guard of anything that learns or is tuned."""
    leaked = [(s, i) for s, i in starts if start_split(s, i) != "dev"]
    if leaked:
        shown = ", ".join(f"init state {i}" if i is not None else f"seed {s}" for s, i in leaked[:5])
        raise InvalidInput(f"{what} may use dev-split starts only (LIBERO initial states "
                           f"{LIBERO_DEV_STATES.start}-{LIBERO_DEV_STATES.stop - 1}, sampled seeds below "
                           f"{SAMPLED_TEST_START}); got test {shown}" + (" ..." if len(leaked) > 5 else ""),
                           field="seed")


def assert_dev(starts: Sequence[int], kind: Literal["init_state", "seed"]) -> None:
    """Raise unless every start is in the dev split: what anything that learns or is tuned must call."""
    of = init_state_split if kind == "init_state" else seed_split
    leaked = [s for s in starts if of(s) != "dev"]
    if leaked:
        raise InvalidInput(f"only dev-split {kind}s may be used to learn or tune; got test {kind}s {leaked[:5]}"
                           + (" ..." if len(leaked) > 5 else ""), field=kind)
