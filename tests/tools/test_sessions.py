"""SessionManager: cap, unknown ids, idle expiry, exclusive use — over the kinematic fake backend."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from core.errors import CapacityExceeded, InvalidState, UnknownSession, UnknownSuite, UnknownTask
from sim.fake import SUITE, FakeBackend
from tools.sessions import SessionManager


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock():
    return Clock()


@pytest.fixture
def mgr(clock):
    m = SessionManager(max_sessions=2, idle_timeout_s=60, busy_wait_s=0.0, clock=clock)
    m.register_backend(SUITE, FakeBackend())
    yield m
    m.close_all()


def test_cap_gives_a_clear_error_and_keeps_live_sessions(mgr):
    a = mgr.create(SUITE, 0, seed=1)
    b = mgr.create(SUITE, "lift_the_cube")
    with pytest.raises(CapacityExceeded, match="2 of 2") as err:
        mgr.create(SUITE, 0)
    assert sorted(err.value.details["live"]) == sorted([a.session_id, b.session_id])
    assert mgr.live_ids() == sorted([a.session_id, b.session_id])
    mgr.close(a.session_id)
    mgr.create(SUITE, 0)  # a freed slot is usable again


def test_unknown_session_lists_live_ids(mgr):
    a = mgr.create(SUITE, 0)
    with pytest.raises(UnknownSession) as err:
        mgr.get(a.session_id[:-1] + "z")
    assert a.session_id in str(err.value) and err.value.field == "session_id"


def test_unknown_suite_and_task_suggest_names(mgr):
    with pytest.raises(UnknownSuite):
        mgr.create("no_such_suite_anywhere", 0)
    with pytest.raises(UnknownTask, match="lift_the_cube"):
        mgr.create(SUITE, "lift_the_cub")


def test_idle_sessions_expire_and_are_closed(mgr, clock):
    a = mgr.create(SUITE, 0)
    events = []
    mgr.on_change(lambda sid, ev: events.append((sid, ev)))
    clock.now = 30
    mgr.get(a.session_id)  # touching it resets its idle time
    clock.now = 80
    assert mgr.expire_idle() == []
    clock.now = 200
    assert mgr.expire_idle() == [a.session_id]
    assert (a.session_id, "expired") in events
    with pytest.raises(Exception, match="closed"):
        a.sim.observe()
    assert len(mgr) == 0


def test_a_session_in_use_is_neither_shared_nor_expired(mgr, clock):
    a = mgr.create(SUITE, 0)
    entered, release = threading.Event(), threading.Event()

    def hold() -> None:
        with mgr.use(a.session_id, "run_policy"):
            entered.set()
            release.wait(10)

    t = threading.Thread(target=hold)
    t.start()
    assert entered.wait(10)
    with pytest.raises(InvalidState, match="busy with run_policy"):
        with mgr.use(a.session_id):
            pass
    clock.now = 10_000
    assert mgr.expire_idle() == []
    release.set()
    t.join(10)
    with mgr.use(a.session_id) as live:
        live.sim.step(np.zeros(7))


def test_free_instruction_keeps_the_scene(mgr):
    live = mgr.create(SUITE, 0, instruction="push the cube towards the plate")
    assert live.instruction == "push the cube towards the plate"
    assert live.task.name == "put_the_cube_on_the_plate"


def test_a_session_belongs_to_its_owner_and_is_unknown_to_everyone_else(mgr):
    a = mgr.view("token:alice").create(SUITE, 0)
    b = mgr.view("token:bob")
    assert b.live_ids() == [] and mgr.live_ids() == [a.session_id] and mgr.owner_of(a.session_id) == "token:alice"
    for call in (lambda: b.get(a.session_id), lambda: b.close(a.session_id)):
        with pytest.raises(UnknownSession) as err:
            call()
        assert err.value.details["choices"] == [] and err.value.suggestions == []
    with pytest.raises(UnknownSession):
        with b.use(a.session_id):
            pass
    assert mgr.view("token:alice").get(a.session_id) is a  # untouched, still hers
    other = mgr.create(SUITE, 0)
    assert len(a.session_id) == 32 and a.session_id != other.session_id
