"""Where a memory bank lives: a SQLite file (the embedded default) or a PostgreSQL server.

:func:`open_backend` picks one from a location: a ``postgresql://`` (or ``postgres://``) URL opens
:class:`memory_store.postgres.PostgresBackend`, anything else is a SQLite file path. Both give the
store the same small surface, so :class:`memory_store.db.MemoryStore` holds no engine-specific SQL:

- ``conn``: ``execute(sql, params)`` / ``executemany`` with SQLite's placeholders (``?``, ``:name``),
  returning cursors that iterate and fetch;
- ``write()``: one transaction holding the bank's write lock (so ids are handed out in commit order,
  which is what lets every reader catch up by high-water mark);
- ``change_token()``: a value that changes whenever another connection commits;
- ``engine_problems()``: the engine's own integrity check;
- ``location`` (what to show a person), ``local_path`` (where files beside the bank may go, or None).
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol

from memory_store import schema
from memory_store.postgres import PostgresBackend, is_postgres_url
from memory_store.schema import Dialect

__all__ = ["Backend", "PostgresBackend", "SqliteBackend", "is_postgres_url", "open_backend"]

class Backend(Protocol):
    dialect: Dialect
    location: str
    conn: Any

    @property
    def local_path(self) -> Path | None: ...  # read-only: a file backend's is a Path, a server's None

    def write(self) -> Any: ...

    def change_token(self) -> object: ...

    def engine_problems(self) -> list[str]: ...

    def close(self) -> None: ...


class SqliteBackend:
    """A memory file opened through :func:`memory_store.schema.connect` (WAL, migrations, identity)."""

    dialect: Dialect = "sqlite"

    def __init__(self, path: str | Path) -> None:
        self.local_path = Path(path)
        self.location = str(self.local_path)
        self.conn: sqlite3.Connection = schema.connect(self.local_path)

    @contextmanager
    def write(self) -> Iterator[sqlite3.Connection]:
        """One IMMEDIATE transaction: the write lock is taken up front, so no deadlock on upgrade."""
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            yield self.conn
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        self.conn.execute("COMMIT")

    def change_token(self) -> object:
        # Changes only when *another* connection commits; the store syncs after its own writes.
        return self.conn.execute("PRAGMA data_version").fetchone()[0]

    def engine_problems(self) -> list[str]:
        problems = [r[0] for r in self.conn.execute("PRAGMA integrity_check") if r[0] != "ok"]
        return problems + [f"foreign key: {tuple(r)}" for r in self.conn.execute("PRAGMA foreign_key_check")]

    def close(self) -> None:
        self.conn.close()


def open_backend(location: str | Path) -> Backend:
    if is_postgres_url(location):
        return PostgresBackend(str(location))
    return SqliteBackend(location)
