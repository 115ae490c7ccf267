"""From the handoff benchmark's per-seed records to rows, figures and the notes the issue asks for.

Pure functions over the JSONL records (``lab.handoff.run``), so a report can be redone
from finished runs without a simulator and tested on hand-written records.

Per pair and condition: n evaluable seeds, successes, rate, Wilson 95% interval, median support
distance of B's start state. Per pair: the paired comparison bridged vs direct (seeds where only
one of them succeeded — the discordant pairs an exact McNemar test reads), the issue's two targets
(bridged ≥ 0.9 × default; direct clearly lower than default, else "no real mismatch"), and the
bridge's construction time (p50 over all bridges, retrieval excluded and included).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from core.stats import wilson
from lab.report import BenchReport

CONDITIONS: tuple[str, ...] = ("direct", "bridged", "nearest", "default")


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value for b vs c discordant pairs (binomial with p = 1/2)."""
    n = b + c
    if n == 0:
        return 1.0
    k = min(b, c)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n
    return min(1.0, 2 * tail)


def _median(values: Iterable[float | None]) -> float | None:
    v = [float(x) for x in values if x is not None]
    return float(np.median(v)) if v else None


def pair_rows(key: str, label: str, records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    ev = [r for r in records if r.get("evaluable")]
    rows = []
    for cond in CONDITIONS:
        got = [r["conditions"][cond] for r in ev if cond in r.get("conditions", {})]
        k, n = sum(bool(c["success"]) for c in got), len(got)
        lo, hi = wilson(k, n)
        bridges = [c["bridge"] for c in got if "bridge" in c]
        rows.append({
            "pair": label, "condition": cond, "n": n, "successes": k, "success_rate": k / n if n else None,
            "ci95_low": lo, "ci95_high": hi,
            "start_support_p50": _median(c.get("start_support") for c in got),
            "bridge_errors": sum(1 for b in bridges if "error" in b),
            "bridge_reached": sum(1 for b in bridges if b.get("reached")),
            # the 'no bridge needed' rule: A's terminal state was already in B's region, at/ahead of its anchors
            "bridge_not_needed": sum(1 for b in bridges if b.get("needed") is False),
            "a_by_expert": sum(1 for r in ev if r.get("a_source") == "privileged_expert"),
            "not_evaluable": sum(1 for r in records if not r.get("evaluable")),
            "key": key,
        })
    return rows


def pair_notes(label: str, rows: Sequence[dict[str, Any]], records: Sequence[dict[str, Any]]) -> list[str]:
    rate = {r["condition"]: r["success_rate"] for r in rows}
    n = rows[0]["n"]
    notes: list[str] = []
    if not n:
        return [f"{label}: no evaluable seeds (the setup failed even with the expert)"]
    experts = rows[0]["a_by_expert"]
    if experts:
        notes.append(f"{label}: A's terminal state came from the privileged expert on {experts}/{n} seeds "
                     "(A's own policy failed its subtask there)")
    if rate.get("bridged") is None:
        notes.append(f"{label}: B never succeeded on the memory seeds: no memory bank to bridge to")
        return notes
    d, dft, br, nn = rate["direct"], rate["default"], rate["bridged"], rate["nearest"]
    if dft == 0:
        notes.append(f"{label}: B fails from its own default start too (0/{n}): the pair measures B's competence, "
                     "not the handoff")
    elif d >= dft - 0.1:
        notes.append(f"{label}: direct handoff ({d:.2f}) is not clearly below the default start ({dft:.2f}): this "
                     "pair has no real start-state mismatch, so it cannot show what the bridge adds")
    ev = [r for r in records if r.get("evaluable") and {"direct", "bridged"} <= set(r.get("conditions", {}))]
    b = sum(1 for r in ev if r["conditions"]["bridged"]["success"] and not r["conditions"]["direct"]["success"])
    c = sum(1 for r in ev if r["conditions"]["direct"]["success"] and not r["conditions"]["bridged"]["success"])
    bridges = [r["conditions"][c]["bridge"] for r in ev for c in ("bridged", "nearest")
               if "bridge" in r["conditions"].get(c, {})]
    errors = [b["error"] for b in bridges if "error" in b]
    if errors:
        common = max(set(e.split(":")[0] for e in errors), key=lambda k: sum(e.startswith(k) for e in errors))
        notes.append(f"{label}: {len(errors)} of {len(bridges)} bridges (rank_svm and nearest) could not be built "
                     f"(mostly {common}: '{next(e for e in errors if e.startswith(common))[:160]}'); B then "
                     "started from A's terminal state, as in the direct condition")
    target = "met" if br >= 0.9 * dft else "missed"
    if dft == 0:
        target = "not assessable: B never succeeds from its default start"
    notes.append(f"{label}: bridged {br:.2f} vs 0.9 x default {0.9 * dft:.2f} ({target}); direct {d:.2f}; "
                 f"nearest-target bridge {nn:.2f}; paired bridged-vs-direct: {b} seeds only bridged succeeded, "
                 f"{c} only direct (exact McNemar p = {mcnemar_exact(b, c):.3g})")
    return notes


def construction_times(records: Sequence[dict[str, Any]], estimator: str = "rank_svm") -> dict[str, float | None]:
    """p50 construction time over every bridge built with ``estimator`` (``n`` = how many)."""
    bridges = [c["bridge"] for r in records for c in r.get("conditions", {}).values()
               if "bridge" in c and c["bridge"].get("estimator") == estimator and "build_ms" in c["bridge"]]
    return {"n": float(len(bridges)),
            "build_p50_ms": _median(b["build_ms"] for b in bridges),
            "with_retrieval_p50_ms": _median(b["build_ms"] + b["retrieval_ms"] for b in bridges)}


def report_from_records(pairs: Sequence[Any], records: Sequence[dict[str, Any]],
                        name: str = "bridge_handoff") -> BenchReport:
    rows: list[dict[str, Any]] = []
    notes: list[str] = []
    figures: dict[str, Any] = {}
    for pair in pairs:
        recs = [r for r in records if r.get("pair") == pair.key]
        prow = pair_rows(pair.key, pair.label, recs)
        rows += prow
        notes += pair_notes(pair.label, prow, recs)
        for r in prow:
            figures[f"{pair.key}|{r['condition']}"] = r["success_rate"]
            figures[f"{pair.key}|{r['condition']}|n"] = r["n"]
    times = construction_times(records)
    figures |= {f"construction.{k}": v for k, v in times.items()} | {"construction.target_ms": 50.0}
    if times["build_p50_ms"] is not None and times["with_retrieval_p50_ms"] is not None:
        notes.append(f"bridge construction in the real sessions (rank_svm, {int(times['n'] or 0)} bridges): p50 "
                     f"{times['build_p50_ms']:.1f} ms without retrieval, {times['with_retrieval_p50_ms']:.1f} ms "
                     "with anchor retrieval (text + visual); target 50 ms, motion execution excluded")
    return BenchReport(name, figures, rows=rows, notes=notes)
