"""What ``--quick`` runs: a smoke run of a benchmark's whole pipeline, about a minute on a 2-core machine.

A quick run is not a smaller sample of the figure (three starts of every case would take as long as
the figure and mean as little as one): it is one start (LIBERO initial state 0, placement seed 0) of
one case of each kind the benchmark measures, so that every code path runs and the table has its
shape. Its figures say the pipeline works; the full run's are the ones to report.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any, TypeVar

T = TypeVar("T")

QUICK_STARTS = range(1)


def _name(case: Any) -> Any:
    """A case's default key: its ``name``."""
    return case.name


def pick(cases: Sequence[T], wanted: Iterable[Any], key: Callable[[T], Any] = _name) -> tuple[T, ...]:
    """The cases whose ``key`` is in ``wanted``, in the benchmark's order. Every wanted key must name a
    case: a quick run that silently lost its case after a rename would run less than it claims."""
    wanted = list(wanted)
    keys = [key(c) for c in cases]
    missing = [w for w in wanted if w not in keys]
    if missing:
        raise KeyError(f"quick cases not in the benchmark: {missing}")
    return tuple(c for c, k in zip(cases, keys, strict=True) if k in wanted)
