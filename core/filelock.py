"""An exclusive lock shared by the processes that write one store file (``flock`` on a sidecar file).

Eval workers share one ROBOHARNESS_HOME: two processes that each read a store, change it and write it
back would lose one of the changes. Writers hold this lock around read-modify-write. ``flock`` locks
belong to the open file description, so, unlike POSIX record locks, closing another descriptor of the
same file in this process does not drop them.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def lock_path(path: Path) -> Path:
    return path.parent / f".{path.name}.lock"


@contextmanager
def exclusive(path: Path) -> Iterator[None]:
    """Hold the writers' lock of ``path`` (blocking) for the ``with`` body."""
    lp = lock_path(path)
    lp.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(lp, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing the only descriptor of this open file description releases the lock


def fingerprint(path: Path) -> tuple[int, int, int] | None:
    """Changes whenever the file is replaced or rewritten (inode, size, mtime); None when it is absent."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_size, st.st_mtime_ns
