"""Execution statistics: per policy x task type x context, with a Beta posterior on success.

Counts live in the ``stats`` table, updated inside the same transaction that records a trajectory
(so counts and trajectories never disagree) by one upsert that adds to the stored cell, so
concurrent writers never lose an increment. Queries sum the matching cells and then form the
posterior Beta(1 + s, 1 + f) — a uniform prior — with its mean and equal-tailed 95% interval.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any

from core.errors import InvalidInput

GROUP_COLUMNS: tuple[str, ...] = ("policy", "skill", "scene", "objects", "perturbation")


@dataclass(frozen=True)
class PolicyStat:
    group: dict[str, str]  # the grouping columns and their values
    successes: int
    failures: int
    trials: int
    mean_duration_s: float | None
    std_duration_s: float | None
    posterior_mean: float  # E[p] under Beta(1 + s, 1 + f)
    ci95_low: float
    ci95_high: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def beta_posterior(successes: int, failures: int, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and equal-tailed interval of Beta(1 + s, 1 + f)."""
    from scipy.stats import beta

    a, b = 1.0 + successes, 1.0 + failures
    tail = (1.0 - level) / 2.0
    return a / (a + b), float(beta.ppf(tail, a, b)), float(beta.ppf(1.0 - tail, a, b))


def record(conn: Any, key: dict[str, str], success: bool, duration_s: float | None) -> None:
    """Add one outcome to its cell. Call inside the trajectory's transaction."""
    d = float(duration_s) if duration_s is not None else None
    conn.execute(
        """INSERT INTO stats(policy, skill, scene, objects, perturbation, successes, failures,
                             duration_n, duration_sum, duration_sq_sum, updated_at)
           VALUES (:policy, :skill, :scene, :objects, :perturbation, :s, :f, :dn, :d, :d2, :now)
           ON CONFLICT(policy, skill, scene, objects, perturbation) DO UPDATE SET
             successes = stats.successes + excluded.successes, failures = stats.failures + excluded.failures,
             duration_n = stats.duration_n + excluded.duration_n,
             duration_sum = stats.duration_sum + excluded.duration_sum,
             duration_sq_sum = stats.duration_sq_sum + excluded.duration_sq_sum, updated_at = excluded.updated_at""",
        {**key, "s": int(success), "f": int(not success), "dn": int(d is not None), "d": d or 0.0,
         "d2": (d or 0.0) ** 2, "now": time.time()},
    )


def query(conn: Any, filters: dict[str, str | None],
          group_by: tuple[str, ...] = ("policy", "skill")) -> list[PolicyStat]:
    """Sum the cells matching ``filters`` (None = any), grouped by ``group_by`` columns."""
    for col in (*filters, *group_by):
        if col not in GROUP_COLUMNS:

            raise InvalidInput(f"unknown statistics column {col!r}; one of {GROUP_COLUMNS}", field="group_by")
    where = [f"{c} = :{c}" for c, v in filters.items() if v is not None]
    cols = ", ".join(group_by) if group_by else "'all'"
    sql = (f"SELECT {cols + ', ' if group_by else ''}SUM(successes), SUM(failures), SUM(duration_n), "
           f"SUM(duration_sum), SUM(duration_sq_sum) FROM stats "
           f"{'WHERE ' + ' AND '.join(where) if where else ''} "
           f"{'GROUP BY ' + cols + ' ORDER BY ' + cols if group_by else ''}")
    out = []
    for row in conn.execute(sql, {c: v for c, v in filters.items() if v is not None}):
        g = dict(zip(group_by, row[: len(group_by)], strict=True))
        s, f, dn, dsum, dsq = row[len(group_by):]
        if s is None:
            continue
        mean_d = dsum / dn if dn else None
        std_d = math.sqrt(max(dsq / dn - mean_d * mean_d, 0.0)) if dn and mean_d is not None else None
        m, lo, hi = beta_posterior(int(s), int(f))
        out.append(PolicyStat(g, int(s), int(f), int(s + f), mean_d, std_d, m, lo, hi))
    return out
