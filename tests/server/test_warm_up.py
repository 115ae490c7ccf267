"""The server's background warm-up (server/warm_up.py): once per process, each step timed or its
failure reported, never raised into the server; off when the settings say so."""

from __future__ import annotations

import pytest

import server.warm_up as warm
from server.services import build_context
from server.settings import Settings


def test_each_step_is_timed_and_a_failing_one_is_reported_not_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    ran = []

    def broken() -> None:
        raise RuntimeError("no weights here")

    monkeypatch.setattr(warm, "STEPS", (("first", lambda: ran.append("first")), ("broken", broken),
                                        ("last", lambda: ran.append("last"))))
    w = warm.WarmUp().start()
    assert w.wait(30)
    assert ran == ["first", "last"]  # a failure does not stop the loads after it
    assert isinstance(w.report["first"], float) and isinstance(w.report["last"], float)
    assert w.report["broken"] == "failed: RuntimeError: no weights here"


def test_the_settings_turn_it_off_and_on(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    started = []
    monkeypatch.setattr(warm, "_process", None)
    monkeypatch.setattr(warm, "STEPS", (("noted", lambda: started.append(True)),))
    off = build_context(Settings(fake_sim=True, resources_dir=tmp_path, warm_up=False))
    assert "warm_up" not in off.factories and started == []
    on = build_context(Settings(fake_sim=True, resources_dir=tmp_path, warm_up=True))
    assert on.service("warm_up").wait(30) and started == [True]
    again = build_context(Settings(fake_sim=True, resources_dir=tmp_path, warm_up=True))
    assert again.service("warm_up") is on.service("warm_up") and started == [True]  # once per process


@pytest.mark.sim
def test_the_real_warm_up_loads_everything_a_first_call_would() -> None:
    report = warm.WarmUp().start()
    assert report.wait(600)
    assert set(report.report) == {name for name, _ in warm.STEPS}
    failed = {k: v for k, v in report.report.items() if not isinstance(v, float)}
    assert not failed, failed
