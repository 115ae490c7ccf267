"""Copying a whole memory bank to another location, between any two backends, in one transaction.

What gives each evaluation ablation its own PostgreSQL bank (a copy of the user's, as a private data
home copies the SQLite file), and what moves a bank seeded on a laptop into the server a cluster
shares. Rows keep their ids, so the copy is the same bank: retrieval, statistics and node links agree.
The destination must hold no trajectory yet; it is written in one transaction with a ``copied_from``
note, so an interrupted copy leaves nothing and a finished one is not repeated.
"""

from __future__ import annotations

from pathlib import Path

from core.errors import StoreError
from memory_store import schema
from memory_store.backends import open_backend

COPIED_FROM = "copied_from"
CHUNK = 2000  # rows per round trip: bounded memory with images in the rows


def copy_bank(source: str | Path, destination: str | Path) -> int:
    """Copy every row of ``source`` into ``destination`` (created if absent); returns the trajectories
    copied, 0 when the destination already holds this copy."""
    src, dst = open_backend(source), open_backend(destination)
    try:
        done = dst.conn.execute("SELECT value FROM meta WHERE key = ?", (COPIED_FROM,)).fetchone()
        if done is not None:
            return 0
        if dst.conn.execute("SELECT COUNT(*) FROM trajectories").fetchone()[0]:
            raise StoreError(f"{dst.location} already holds trajectories; a bank is copied only into an empty one",
                             details={"destination": dst.location})
        copied = 0
        with dst.write() as out:
            for table in schema.TABLES:
                out.execute(f"DELETE FROM {table}")  # what opening wrote (encoder rows): replaced by the source's
                cur = src.conn.execute(f"SELECT * FROM {table}")
                cols = [d[0] for d in cur.description]
                insert = f"INSERT INTO {table}({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})"
                while rows := cur.fetchmany(CHUNK):
                    out.executemany(insert, [tuple(r) for r in rows])
                    if table == "trajectories":
                        copied += len(rows)
            if dst.dialect == "postgresql":  # explicit ids were inserted: the identity columns continue after them
                for table in ("encoders", "instructions", "trajectories", "nodes"):
                    out.execute(f"SELECT setval(pg_get_serial_sequence('{table}', 'id'), "
                                f"COALESCE((SELECT MAX(id) FROM {table}), 0) + 1, false)")
            out.execute("INSERT INTO meta(key, value) VALUES (?, ?)", (COPIED_FROM, src.location))
        return copied
    finally:
        src.close()
        dst.close()
