"""Validation before retention: paired episodes, an exact paired test, and the keep/reject rule.

Each seed is run once with the current setting (A) and once with the proposed update (B), so the two
outcomes of a seed share everything but the update. Discordant pairs decide: b = seeds that fail
under A and succeed under B, c = the reverse. The exact McNemar test (a two-sided binomial test on
b of b + c discordant pairs with p = 1/2) says whether the difference is beyond chance.

Rule: keep the update iff it is strictly better on the paired set (b > c), or, where the caller
allows ties, equal (b = c) with at least one success among the validation episodes: a tie in which
every run failed shows nothing about the update (a step budget too short for any run to succeed would
otherwise push any change through). A tie where every run succeeded both ways shows nothing either,
for the mechanisms that ask for a failure to be fixed. The decision names which case applied.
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
    return min(1.0, 2.0 * float(tail))


DECISIONS = {
    "strictly_better": "kept: more episodes improved than worsened",
    "equal_with_success": "kept: as many improved as worsened, with at least one success",
    "worse": "rejected: more episodes worsened than improved",
    "tie_not_allowed": "rejected: a tie, and this mechanism keeps only a strictly better update",
    "tie_without_success": "rejected: a tie in which no episode succeeded shows nothing about the update",
    "tie_without_failure": "rejected: a tie in which every episode succeeded both ways shows nothing to fix",
}


@dataclass(frozen=True)
class Decision:
    kept: bool
    because: str  # a key of DECISIONS

    def to_dict(self) -> dict[str, object]:
        return {"kept": self.kept, "because": self.because, "explanation": DECISIONS[self.because]}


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

    def decide(self, allow_ties: bool = False, tie_needs_failure: bool = False) -> Decision:
        """Improved pairs beat worsened ones; with ``allow_ties``, equal counts do too, provided some
        episode succeeded. With ``tie_needs_failure`` a tie counts only where some 'before' run failed:
        with every run a success both ways the set shows nothing about the change (kept ties of that
        kind let shared grasp offsets drift step by step until the grasp failed)."""
        if self.improved > self.worsened:
            return Decision(True, "strictly_better")
        if self.improved < self.worsened:
            return Decision(False, "worse")
        if not allow_ties:
            return Decision(False, "tie_not_allowed")
        if not any(self.after):
            return Decision(False, "tie_without_success")
        if tie_needs_failure and all(self.before):
            return Decision(False, "tie_without_failure")
        return Decision(True, "equal_with_success")

    def keep(self, allow_ties: bool = False, tie_needs_failure: bool = False) -> bool:
        return self.decide(allow_ties, tie_needs_failure).kept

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
