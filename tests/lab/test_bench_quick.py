"""The --quick contract (lab/bench/quick.py) and `roboharness bench all` (lab/bench/every.py)."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from lab.bench import expert, policies, tamp
from lab.bench.every import run_every
from lab.bench.quick import QUICK_STARTS, pick
from lab.bench.tamp_lh import LH_CASES, LH_REFUSALS
from lab.benchmarks import BENCHMARKS, DESCRIPTIONS


@dataclass(frozen=True)
class Case:
    name: str
    condition: str = "default"


CASES = (Case("a"), Case("b"), Case("b", "noise"), Case("c"))


def test_pick_keeps_the_benchmarks_order_and_every_match() -> None:
    assert pick(CASES, ["c", "a"]) == (Case("a"), Case("c"))
    assert pick(CASES, ["b"]) == (Case("b"), Case("b", "noise"))
    assert pick(CASES, [("b", "noise")], key=lambda c: (c.name, c.condition)) == (Case("b", "noise"),)


def test_pick_refuses_a_quick_case_the_benchmark_no_longer_has() -> None:
    with pytest.raises(KeyError, match="renamed"):
        pick(CASES, ["a", "renamed"])


def test_every_quick_plan_names_cases_that_exist_and_runs_one_start() -> None:
    assert list(QUICK_STARTS) == [0]
    assert policies.row_seeds(True) == QUICK_STARTS and policies.lh_row_seeds(True) == QUICK_STARTS
    assert len(pick(policies.EXPERT_CASES, policies.QUICK_EXPERT)) == len(policies.QUICK_EXPERT)
    assert len(pick(LH_CASES, policies.QUICK_LH)) == len(policies.QUICK_LH)
    assert len(pick(LH_REFUSALS, policies.QUICK_REFUSALS)) == len(policies.QUICK_REFUSALS)
    chosen = pick(tamp.TAMP_CASES, tamp.QUICK_CASES, key=lambda c: (c.name, c.condition))
    assert len(chosen) == len(tamp.QUICK_CASES)
    assert {c.in_competence for c in chosen} == {True, False}  # both halves of the table
    from sim.suites import list_tasks

    assert all(len(list_tasks(s)) > i for s, i in expert.QUICK_TASKS.items())


def test_every_benchmark_is_described_for_the_list() -> None:
    assert set(DESCRIPTIONS) == set(BENCHMARKS)
    assert "all" not in BENCHMARKS  # `bench all` runs them; it is not one of them


def test_bench_all_reports_a_benchmark_that_fails_with_its_error_and_goes_on() -> None:
    logged: list[str] = []
    echoed: list[str] = []
    report = run_every(["no_such_benchmark", "also_missing"], quick=True, log=logged.append, echo=echoed.append)
    assert [r["benchmark"] for r in report.rows] == ["no_such_benchmark", "also_missing"]
    assert not any(r["ok"] for r in report.rows)
    assert "no_such_benchmark" in report.rows[0]["error"]
    assert report.figures["failed"] == ["no_such_benchmark", "also_missing"]
    assert all(r["cpu_s"] > 0 and r["wall_s"] > 0 for r in report.rows)  # a child process ran for each
    assert any("FAILED" in m for m in logged)
    assert any("unknown name 'also_missing'" in line for line in echoed)  # its output is shown as it runs


def test_bench_list_names_each_benchmark_with_what_it_measures(capsys: pytest.CaptureFixture[str]) -> None:
    from cli.main import main

    assert main(["bench", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == [*BENCHMARKS, "all"]
    assert all(len(line.split()) > 2 for line in lines)  # a name and what it measures
