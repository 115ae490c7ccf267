"""Phase accounting: off by default, exclusive time when on, one stack per thread."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest

from core import phases


@pytest.fixture
def counting() -> Iterator[None]:
    was = phases.enabled()
    phases.reset()
    phases.enable()
    yield
    phases.reset()
    if not was:
        phases.disable()


def _busy(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def test_off_by_default_a_phase_counts_nothing() -> None:
    assert not phases.enabled()
    before = phases.totals()
    with phases.timed("sim_step"):
        _busy(0.001)
    assert phases.totals() == before


def test_a_nested_phase_counts_for_itself_only(counting: None) -> None:
    with phases.timed("recording"):
        _busy(0.01)
        with phases.timed("render"):
            _busy(0.02)
    t = phases.totals()
    assert t["render"][1] == 1 and t["recording"][1] == 1
    assert t["render"][0] >= 0.02
    assert 0.01 <= t["recording"][0] < 0.02  # the render inside it is not counted twice


def test_a_film_frame_counts_what_runs_inside_it_as_its_own(counting: None) -> None:
    with phases.timed("film"):
        _busy(0.005)
        with phases.timed("render"):
            _busy(0.02)
            with phases.timed("perception"):
                _busy(0.005)
    with phases.timed("render"):  # a render outside a film frame is the render's again
        _busy(0.001)
    t = phases.totals()
    assert t["film"][1] == 1 and t["film"][0] >= 0.03
    assert t["render"][1] == 1 and t["render"][0] < 0.02
    assert "perception" not in t


def test_since_gives_what_was_counted_after_a_reading(counting: None) -> None:
    with phases.timed("policy"):
        pass
    before = phases.totals()
    with phases.timed("safety"):
        _busy(0.001)
    assert set(phases.since(before)) == {"safety"}


def test_threads_nest_apart_and_add_up_together(counting: None) -> None:
    def work() -> None:
        with phases.timed("sim_step"):
            _busy(0.005)

    with phases.timed("policy"):
        t = threading.Thread(target=work)
        t.start()
        t.join(timeout=10)
    totals = phases.totals()
    assert totals["sim_step"][1] == 1
    assert totals["policy"][0] >= totals["sim_step"][0]  # another thread's phase is not nested in this one


def test_an_unknown_phase_is_refused_when_counting(counting: None) -> None:
    with pytest.raises(ValueError, match="unknown phase"):
        phases.timed("physics")
