"""Validation before retention: paired episodes, an exact paired test, and the keep/reject rule.

Each seed is run once with the current setting (A) and once with the proposed update (B), so the two
outcomes of a seed share everything but the update. Discordant pairs decide: b = seeds that fail
under A and succeed under B, c = the reverse. The exact McNemar test (a two-sided binomial test on
b of b + c discordant pairs with p = 1/2) says whether the difference is beyond chance.

Rule (never worse): keep the update iff success under B ≥ success under A on the paired set, i.e.
b ≥ c. A strictly better update is reported with its p-value; an equal one is kept (it is not worse)
only when the caller allows ties (metadata changes, which alter no behaviour, always tie).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value for b vs c discordant pairs."""
    n = b + c
    if n == 0:
        return 1.0
    k = min(b, c)
    tail = sum(comb(n, i) for i in range(0, k + 1)) / 2**n
    return min(1.0, 2 * tail)


@dataclass(frozen=True)
class PairedResult:
    seeds: tuple[int, ...]
    before: tuple[bool, ...]
    after: tuple[bool, ...]

    def __post_init__(self) -> None:
        if not (len(self.seeds) == len(self.before) == len(self.after)):
            raise ValueError("paired results need one before and one after outcome per seed")

    @property
    def n(self) -> int:
        return len(self.seeds)

    @property
    def success_before(self) -> float:
        return sum(self.before) / self.n if self.n else 0.0

    @property
    def success_after(self) -> float:
        return sum(self.after) / self.n if self.n else 0.0

    @property
    def improved(self) -> int:  # b
        return sum(1 for x, y in zip(self.before, self.after, strict=True) if not x and y)

    @property
    def worsened(self) -> int:  # c
        return sum(1 for x, y in zip(self.before, self.after, strict=True) if x and not y)

    @property
    def p_value(self) -> float:
        return mcnemar_exact(self.improved, self.worsened)

    def keep(self, allow_ties: bool = False, tie_needs_failure: bool = False) -> bool:
        """Improved pairs beat worsened ones; with ``allow_ties``, equal counts do too. With
        ``tie_needs_failure`` a tie counts only where some 'before' run failed: with every run a success
        both ways the set shows nothing about the change. (Keeping those let a shared eval home's
        cream-cheese grasp drift three steps on 1.0 -> 1.0 ties, after which TAMP's cream cheese
        failed: lh07, session 8.)"""
        if self.improved > self.worsened:
            return True
        return allow_ties and self.improved == self.worsened and not (tie_needs_failure and all(self.before))

    def to_dict(self) -> dict[str, object]:
        return {
            "test": "exact McNemar (paired seeds)",
            "n_pairs": self.n,
            "seeds": list(self.seeds),
            "success_before": self.success_before,
            "success_after": self.success_after,
            "improved_pairs": self.improved,
            "worsened_pairs": self.worsened,
            "p_value": self.p_value,
        }
