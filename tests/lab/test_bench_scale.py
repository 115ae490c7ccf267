"""`roboharness bench scale`'s parts at small sizes, on both backends and both executors: the figures
are measured, not assumed (0 lost, exact statistics, 0 partial trajectories are checked, not set)."""

from __future__ import annotations

import pytest

from lab.bench import scale


@pytest.fixture(params=["sqlite", "postgresql"])
def new_bank(request, tmp_path):
    if request.param == "sqlite":
        counter = iter(range(100))
        return lambda: str(tmp_path / f"m{next(counter)}.sqlite")
    return request.getfixturevalue("pg_cluster").new_bank_url


def test_memory_latency_is_measured_on_a_real_bank(new_bank):
    r = scale.memory_latency(new_bank(), 1500, 20, seed=0)
    assert r["nodes"] == 1500 and r["write_nodes_per_s"] > 0 and 0 < r["retrieve_p50_ms"] <= r["retrieve_p95_ms"]


def test_concurrent_writers_are_counted_against_what_they_wrote(new_bank):
    r = scale.concurrent_writers(new_bank(), writers=2, per_writer=5)
    assert r == {**r, "trajectories": 10, "lost": 0, "statistics_exact": True, "integrity_ok": True}


def test_a_writer_killed_mid_transaction_leaves_no_partial_trajectory(new_bank):
    r = scale.kill_mid_transaction(new_bank, (2,))
    assert r == {"kills": 1, "partial_trajectories": 0, "banks_intact": 1, "committed_kept": 2}


def test_the_quick_executor_comparison_runs_the_same_work_on_both(tmp_path, monkeypatch, ray_cluster):
    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path / "home"))
    r = scale.executor_overhead(True, tmp_path)
    for kind in ("pool", "ray"):
        assert r[kind]["items"] == 4 and r[kind]["failed"] == 0 and r[kind]["mean_dispatch_s"] >= 0
    assert isinstance(r["overhead_pct"], float)
