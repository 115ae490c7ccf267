"""Functions the executor tests run in worker processes (module level, so a worker can import them)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path


def square(x: int) -> int:
    return x * x


def fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three is not allowed")
    return x


def die_once(marker: str | None) -> int:
    """SIGKILLs its own worker the first time (noted in ``marker``), returns the pid the second time;
    with no marker, just returns the pid."""
    path = Path(marker) if marker else None
    if path is not None and not path.exists():
        path.write_text("died once")
        os.kill(os.getpid(), signal.SIGKILL)
    return os.getpid()


def always_die(_: object) -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def dies_on_zero(x: int) -> int:
    if x == 0:
        always_die(x)
    return x


def block(arg: tuple[str, int]) -> int:
    """Write the worker's pid to ``folder/<k>.pid``; item 0 returns at once, the others wait (bounded)
    for a file that never comes."""
    folder, k = arg
    tmp = Path(folder, f"{k}.pid.tmp")  # written whole, then renamed: a reader never sees an empty pid file
    tmp.write_text(str(os.getpid()))
    os.replace(tmp, Path(folder, f"{k}.pid"))
    deadline = time.monotonic() + 120
    while k and time.monotonic() < deadline and not Path(folder, "release").exists():
        time.sleep(0.05)
    return k


def environment(_: object) -> tuple[str | None, int]:
    return os.environ.get("PYTHONHASHSEED"), hash("roboharness")
