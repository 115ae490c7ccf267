"""The server benchmark's yardsticks are what they claim: the bare same-payload tools answer exactly
what RoboHarness answers, and the median's interval brackets it."""

from __future__ import annotations

import random
from pathlib import Path

import anyio
import pytest
from mcp import Client

from lab.bench.server import _payloads, median_ci
from lab.bench.server_peers import bare_server
from tests.server.helpers import build_test_mcp


def test_the_bare_same_payload_tools_answer_what_roboharness_answers(tmp_path: Path) -> None:
    srv = build_test_mcp(tmp_path)
    try:
        payloads = _payloads(srv)

        async def main() -> None:
            async with Client(srv) as ours, Client(bare_server(payloads)) as bare:
                names = {t.name for t in (await bare.list_tools()).tools}
                assert names == {"trivial", "list_tasks", "get_policy_card"}
                for name, args in (("get_policy_card", {"name": "tamp"}),
                                   ("list_tasks", {"suite": "libero_goal", "limit": 1})):
                    a, b = await ours.call_tool(name, args), await bare.call_tool(name, args)
                    assert not a.is_error and not b.is_error
                    assert a.structured_content == b.structured_content

        anyio.run(main)
    finally:
        srv.context.service("sessions").close_all()


def test_the_median_interval_brackets_the_median() -> None:
    rng = random.Random(0)
    values = [rng.lognormvariate(0, 0.5) for _ in range(401)]
    m, lo, hi = median_ci(values)
    assert lo < m < hi
    inside = sum(lo <= v <= hi for v in values) / len(values)
    assert 0.05 < inside < 0.2  # about ±1.96·√n/2 ranks of 401 values around the middle


def test_the_control_pass_is_reported_but_never_counted_as_roboharness() -> None:
    from lab.bench.server import _report, _Table

    tab = _Table()
    ours = {"get_policy_card": {"ours": [1.1] * 9, "bare": [1.0] * 9, "same": [1.05] * 9},
            "list_tasks": {"ours": [1.0] * 9, "bare": [1.0] * 9, "same": [1.0] * 9}}
    control = {name: {"ours": [2.0] * 9, "bare": [1.0] * 9, "same": [1.0] * 9} for name in ours}
    for transport in ("in-process", "stdio", "http"):
        tab.record(transport, ours)
        tab.control(transport, control)
        tab.adapter(transport, {"trivial": {"ours": [1.0] * 9, "bare": [1.0] * 9}})
        tab.cpu(transport, {"get_policy_card": 1.0, "list_tasks": 1.0}, 1.0)
    conc = {"tool": "get_policy_card", "errors": 0, "p50_ms": 1.0, "p95_ms": 2.0, "throughput_calls_s": 100.0}
    f = _report(tab, conc, 9, 1, 5).figures
    assert f["worst_ratio"] == pytest.approx(1.1) and f["worst_vs_same_payload"] == pytest.approx(1.1 / 1.05)
    assert f["worst_control_ratio"] == pytest.approx(2.0) and f["http.control.list_tasks.vs_same_payload"] == 2.0
    assert f["targets"]["ratio_le_1.25"]


def test_the_quick_shape_reports_with_control_cpu_and_adapter_measured_in_process_only() -> None:
    from lab.bench.server import _report, _Table

    tab = _Table()
    ours = {"get_policy_card": {"ours": [1.2] * 9, "bare": [1.0] * 9, "same": [1.1] * 9},
            "list_tasks": {"ours": [1.0] * 9, "bare": [1.0] * 9, "same": [1.0] * 9}}
    for transport in ("in-process", "stdio", "http"):
        tab.record(transport, ours)
    tab.control("in-process", {name: {"ours": [1.0] * 9, "bare": [1.0] * 9, "same": [1.0] * 9} for name in ours})
    tab.adapter("in-process", {"trivial": {"ours": [1.0] * 9, "bare": [1.0] * 9}})
    tab.cpu("in-process", {"get_policy_card": 2.0, "list_tasks": 1.0}, 1.0)
    conc = {"tool": "get_policy_card", "errors": 0, "p50_ms": 1.0, "p95_ms": 2.0, "throughput_calls_s": 100.0}
    f = _report(tab, conc, 9, 1, 5).figures
    assert f["worst_ratio"] == pytest.approx(1.2) and f["worst_cpu_ratio"] == pytest.approx(2.0)
    assert f["worst_control_ratio"] == pytest.approx(1.0) and "stdio.control.get_policy_card.ratio" not in f
