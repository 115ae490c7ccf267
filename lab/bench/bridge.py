"""Benchmark "bridge": construction time and what the ranking model adds, on synthetic banks.

``roboharness bench bridge [--quick]`` writes bench-results/bridge.json and prints the table.

1. **Construction time** (paper target p50 ≤ 50 ms, motion execution excluded): anchors → expansion
   → RankSVM fit → KD-tree → candidate sampling, scoring, constraints → s*, at realistic sizes.
2. **Target quality by estimator** on synthetic demonstration banks with known phase τ: the previous
   policy leaves the arm off-distribution (joint offsets) at an earlier phase; the anchors sit at
   the next policy's handoff phase. For each estimator — ``rank_svm`` (paper), ``knn`` regression,
   ``nearest`` (plain nearest memory state, no progress model) — we report the target's true phase
   gain over the anchors, how often it is ≥ 0 (forward progress), its distance to the *whole*
   demonstration set, motion cost, and the rank correlation of f_score with true phase on held-out
   trajectories.
3. The handoff benchmark in real LIBERO sessions on the roboharness_lh pairs (full run only, or alone
   as ``roboharness bench handoff [--quick]``; sharded and resumable with
   ``python -m lab.handoff.run --pairs lh07 --seeds 20``): :func:`handoff_benchmark`.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from bridge.targets import BridgeConfig, build_bridge, build_distribution
from core.paths import data_home
from lab.bench.synthetic_banks import anchors_at_phase, make_bank, state_at, true_phase
from lab.handoff.pairs import DEFAULT_ORDER, get_pair
from lab.handoff.report import report_from_records
from lab.handoff.run import run_pair
from lab.report import BenchReport


def _timing(quick: bool) -> list[dict[str, Any]]:
    rows = []
    sizes = [(8, 6, 512), (16, 10, 1024), (32, 10, 2048)]
    reps = 15 if quick else 60
    bank = make_bank(n_traj=32, length=150, seed=1)
    s_t = state_at(0.3, q_off=np.full(7, 0.1))
    build_bridge(anchors_at_phase(bank, 0.5, 8), s_t)  # warm imports (sklearn, scipy)
    for k, l, n in sizes:  # noqa: E741
        anchors = anchors_at_phase(bank, 0.5, k)
        cfg = BridgeConfig(l=l, n_candidates=n)
        ms, fit = [], []
        for rep in range(reps):
            t0 = time.perf_counter()
            plan = build_bridge(anchors, s_t, BridgeConfig(**{**cfg.__dict__, "seed": rep}))
            ms.append((time.perf_counter() - t0) * 1e3)
            fit.append(plan.fit_ms)
        rows.append({"part": "construction", "K": k, "l": l, "n_candidates": n,
                     "n_states": k * (2 * l + 1), "p50_ms": float(np.median(ms)),
                     "p95_ms": float(np.percentile(ms, 95)), "fit_p50_ms": float(np.median(fit))})
    return rows


def _quality(quick: bool) -> list[dict[str, Any]]:
    from scipy.stats import spearmanr

    trials = 20 if quick else 100
    out = []
    per: dict[str, dict[str, list[float]]] = {e: {"gain": [], "dist": [], "cost": [], "rho": [], "ms": []}
                                              for e in ("rank_svm", "knn", "nearest")}
    for trial in range(trials):
        rng = np.random.default_rng(trial)
        bank = make_bank(n_traj=24, length=80, seed=100 + trial)
        phase = float(rng.uniform(0.35, 0.65))
        anchors = anchors_at_phase(bank, phase, 8)
        anchor_phase = float(np.mean([bank.phases[i][a.anchor_index] for i, a in enumerate(anchors)]))
        s_t = state_at(phase - 0.15, q_off=rng.normal(0, 0.12, 7))
        held_s = np.concatenate(bank.trajectories[12:])
        held_t = np.concatenate(bank.phases[12:])
        window = np.abs(held_t - phase) < 0.08
        all_demo = np.concatenate(bank.trajectories)
        for est in per:
            cfg = BridgeConfig(estimator=est, seed=trial)
            t0 = time.perf_counter()
            plan = build_bridge(anchors, s_t, cfg)
            per[est]["ms"].append((time.perf_counter() - t0) * 1e3)
            per[est]["gain"].append(float(true_phase(bank, plan.target_state)[0]) - anchor_phase)
            per[est]["dist"].append(float(np.linalg.norm(all_demo - plan.target_state, axis=1).min()))
            per[est]["cost"].append(plan.motion_cost)
            if est != "nearest":
                dist = build_distribution(anchors, cfg)
                per[est]["rho"].append(float(spearmanr(dist.score(held_s[window]), held_t[window]).statistic))
    for est, v in per.items():
        gain = np.array(v["gain"])
        out.append({"part": "target_quality", "estimator": est, "trials": trials,
                    "mean_phase_gain": float(gain.mean()), "forward_fraction": float((gain >= -1e-9).mean()),
                    "mean_demo_distance": float(np.mean(v["dist"])), "mean_motion_cost": float(np.mean(v["cost"])),
                    "heldout_spearman": float(np.mean(v["rho"])) if v["rho"] else None,
                    "p50_ms": float(np.median(v["ms"]))})
    return out


def handoff_benchmark(quick: bool = False, seeds: int = 20, memory_seeds: int = 6,
                      pairs: tuple[str, ...] | None = None) -> BenchReport:
    """The issue's handoff benchmark in real LIBERO sessions (lab.handoff.run): for each
    ordered pair A → B of the roboharness_lh classes, B's success from A's terminal state directly,
    after the bridge, after a nearest-neighbour bridge, and from B's default start, Wilson 95%.
    Resumable: finished seeds are read back from $ROBOHARNESS_HOME/handoff[-quick]/<pair>.jsonl.
    ``quick``: lh07 only, 1 seed, 1 memory rollout (a smoke run of the whole pipeline, lab/bench/quick.py)."""

    if quick:
        pairs, seeds, memory_seeds = pairs or ("lh07",), 1, 1
    chosen = [get_pair(k) for k in (pairs or DEFAULT_ORDER)]
    out = data_home() / ("handoff-quick" if quick else "handoff")
    records = []
    for pair in chosen:
        records += run_pair(pair, range(seeds), out, memory_seeds=memory_seeds)
    return report_from_records(chosen, records)


def run_handoff(quick: bool = False) -> BenchReport:
    """``roboharness bench handoff [--quick]``: the real-session handoff benchmark alone."""
    report = handoff_benchmark(quick=quick)
    report.notes.insert(0, "Conditions per seed start from one snapshot of A's terminal state (paired). "
                           "Per-seed evidence (support distances, bridge plans, setup sources) is in the JSONL files.")
    return report


def run(quick: bool = False) -> BenchReport:
    timing = _timing(quick)
    quality = _quality(quick)
    figures: dict[str, Any] = {
        "construction_p50_ms_K8_l6_n512": timing[0]["p50_ms"],
        "construction_p50_ms_max": max(r["p50_ms"] for r in timing),
        "construction_target_ms": 50.0,
    }
    for r in quality:
        figures[f"{r['estimator']}_mean_phase_gain"] = r["mean_phase_gain"]
        figures[f"{r['estimator']}_forward_fraction"] = r["forward_fraction"]
    notes = [
        "Synthetic banks (lab.bench.synthetic_banks): Panda-like approach trajectories with known phase; "
        "timing excludes motion execution, as the paper's target does.",
        "Real-session handoff benchmark (A→B success direct / bridged / nearest / default start) runs only "
        "in the full benchmark (not --quick), or alone: roboharness bench handoff [--quick].",
    ]
    rows = timing + quality
    if not quick:  # the real-session handoff benchmark: tens of minutes of LIBERO
        handoff = handoff_benchmark()
        rows += [{"part": "handoff", **r} for r in handoff.rows]
        notes = notes[:1] + handoff.notes
        figures |= {f"handoff.{k}": v for k, v in handoff.figures.items()}
    columns = list(dict.fromkeys(k for r in rows for k in r))
    rows = [{c: r.get(c, "") for c in columns} for r in rows]  # one table: every row has every column
    return BenchReport("bridge", figures, rows=rows, notes=notes)
