"""The executors (serial, process pool, local Ray cluster): every item comes back, a worker that dies
is retried once and then recorded as lost, a raising function is not retried, leaving early cancels."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from core.errors import InvalidInput
from lab.executor import PoolExecutor, RayExecutor, SerialExecutor, TaskFailed, make_executor
from tests.lab import executor_tasks as tasks


def _executor(kind: str, request: pytest.FixtureRequest):
    if kind == "ray":
        request.getfixturevalue("ray_cluster")
        return RayExecutor(workers=2)
    return PoolExecutor(2) if kind == "pool" else SerialExecutor()


@pytest.mark.parametrize("kind", ["serial", "pool", "ray"])
def test_every_item_comes_back_in_order_when_asked(kind, request):
    with _executor(kind, request) as ex:
        outs = list(ex.map(tasks.square, range(7), ordered=True))
        assert [o.value for o in outs] == [i * i for i in range(7)] and [o.index for o in outs] == list(range(7))
        assert all(o.attempts == 1 and o.error is None and o.wall_s >= o.run_s >= 0 for o in outs)
        assert sorted(o.value for o in ex.map(tasks.square, range(5))) == [0, 1, 4, 9, 16]


@pytest.mark.parametrize("kind", ["serial", "pool", "ray"])
def test_a_raising_function_is_reported_not_retried(kind, request):
    with _executor(kind, request) as ex:
        outs = {o.index: o for o in ex.map(tasks.fail_on_three, range(5))}
    assert "three is not allowed" in outs[3].error and outs[3].attempts == 1 and not outs[3].lost
    with pytest.raises(TaskFailed, match="three is not allowed"):
        outs[3].unwrap()
    assert [outs[i].unwrap() for i in (0, 1, 2, 4)] == [0, 1, 2, 4]


@pytest.mark.parametrize("kind", ["pool", "ray"])
def test_a_worker_that_dies_is_retried_once_then_recorded_as_lost(kind, request, tmp_path):
    with _executor(kind, request) as ex:
        [once, beside] = sorted(ex.map(tasks.die_once, [str(tmp_path / "a"), None]), key=lambda o: o.index)
        assert once.attempts == 2 and once.error is None and once.value > 0, once
        assert "died" in once.first_loss or "lost" in once.first_loss
        assert beside.error is None and beside.value > 0, beside  # in flight beside it: maybe retried, never lost
        [dead, fine] = sorted(ex.map(tasks.dies_on_zero, [0, 1]), key=lambda o: o.index)
    assert dead.lost and dead.attempts == 2 and dead.value is None and "then" in dead.error, dead
    assert fine.error is None and fine.value == 1, fine  # the one beside it is not lost with it


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


@pytest.mark.parametrize("kind", ["pool", "ray"])
def test_leaving_early_cancels_what_is_still_running(kind, request, tmp_path):
    pid_file = tmp_path / "1.pid"
    ex = _executor(kind, request)
    with ex:
        for out in ex.map(tasks.block, [(str(tmp_path), k) for k in range(2)]):
            assert out.value == 0
            deadline = time.monotonic() + 120
            while not pid_file.exists() and time.monotonic() < deadline:
                time.sleep(0.05)
            break  # item 1 is running, blocked, when we leave: as on Ctrl-C
    pid = int(pid_file.read_text())
    deadline = time.monotonic() + 120
    while not _gone(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _gone(pid), "the blocked worker still runs after the executor was left"
    (Path(tmp_path) / "release").write_text("")


def test_ray_workers_see_the_drivers_hash_seed(ray_cluster):
    with RayExecutor(workers=2) as ex:
        [out] = list(ex.map(tasks.environment, [None]))
    assert out.value == (os.environ.get("PYTHONHASHSEED"), hash("roboharness"))


def test_bad_executor_settings_are_field_errors():
    with pytest.raises(InvalidInput) as info:
        make_executor("threads")
    assert info.value.field == "executor"
    with pytest.raises(InvalidInput) as info:
        make_executor("pool", workers=2, address="auto")
    assert info.value.field == "address"
    assert make_executor("pool", workers=1).kind == "serial" and make_executor("pool", workers=3).kind == "pool"


def test_ctrl_c_in_the_driver_cancels_the_pools_running_work(tmp_path):
    """A real SIGINT to a driver process looping over a pool's results: it stops, and so do its workers."""
    import signal
    import subprocess
    import sys

    driver = ("import sys\nfrom lab.executor import PoolExecutor\nfrom tests.lab import executor_tasks as t\n"
              "with PoolExecutor(2) as ex:\n"
              "    for out in ex.map(t.block, [(sys.argv[1], k) for k in range(3)]):\n"
              "        print('result', out.value, flush=True)\n")
    # The driver takes Ctrl-C as a program started from a terminal does, whatever this process inherited:
    # a test run started in the background (nohup, `cmd &` without job control) ignores SIGINT, and an
    # ignored SIGINT is inherited by every child, which then never sees it.
    proc = subprocess.Popen([sys.executable, "-c", driver, str(tmp_path)], stdout=subprocess.PIPE, text=True,
                            cwd=Path(__file__).resolve().parents[2],
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert proc.stdout.readline().strip() == "result 0"  # items 1 and 2 block
        # Both running: the driver has handed out all its work and waits on results, where a Ctrl-C lands
        # (one sent while it is inside ProcessPoolExecutor.submit is another case, not this test's).
        deadline = time.monotonic() + 120
        while len(list(tmp_path.glob("[12].pid"))) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        pids = [int(p.read_text()) for p in tmp_path.glob("[12].pid")]
        assert len(pids) == 2, "items 1 and 2 did not both start"
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=120) != 0  # KeyboardInterrupt ended it
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stdout.close()
    deadline = time.monotonic() + 120
    while not all(_gone(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert pids and all(_gone(p) for p in pids), "a worker still runs after Ctrl-C"
    (tmp_path / "release").write_text("")


def test_a_pool_that_cannot_start_a_worker_is_replaced_and_the_item_sent_again(monkeypatch):
    """A spawn can find the pool's queue handles closed ("handle is closed", seen under load): the item never
    ran, so it is sent to a fresh pool, uncharged; a machine where no pool can start a worker is an error."""
    from concurrent.futures import ProcessPoolExecutor

    real = ProcessPoolExecutor.submit
    calls = {"n": 0}

    def flaky(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 1:
            raise OSError("handle is closed")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(ProcessPoolExecutor, "submit", flaky)
    with PoolExecutor(2) as ex:
        outs = sorted(ex.map(tasks.square, range(3)), key=lambda o: o.index)
    assert [o.value for o in outs] == [0, 1, 4] and all(o.attempts == 1 and o.error is None for o in outs)

    def never(self, *args, **kwargs):
        raise OSError("handle is closed")

    monkeypatch.setattr(ProcessPoolExecutor, "submit", never)
    with PoolExecutor(2) as ex, pytest.raises(RuntimeError, match="could not start a worker"):
        list(ex.map(tasks.square, range(2)))
