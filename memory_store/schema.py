"""The memory's schema, in one place for both backends, and opening a SQLite memory file safely.

**The migrations** (:data:`MIGRATIONS`) are the one definition of the tables, for SQLite and for
PostgreSQL alike. They are written in the SQL both engines share, with SQLite's type names, and
:func:`render` turns a script into a dialect: for PostgreSQL, ``INTEGER PRIMARY KEY`` (SQLite's
auto-assigned row id) becomes a 64-bit identity column, ``BLOB`` becomes ``BYTEA`` and ``REAL``
becomes ``DOUBLE PRECISION``; nothing else changes. A new migration is appended here once and runs
on both (tests/memory_store runs the store's whole suite against each backend).

**A SQLite file** is a RoboHarness memory when its ``application_id`` is :data:`APPLICATION_ID`; its
``user_version`` is the schema version. A file that is not SQLite, is SQLite of another application,
or fails SQLite's integrity check is refused with :class:`CorruptStore` and left untouched.
Migrations run in one ``BEGIN IMMEDIATE`` transaction each, so a crash mid-migration leaves the
previous version. (PostgreSQL's opening is memory_store/postgres.py.)

WAL journal: readers never block the writer nor each other, and a writer killed with SIGKILL loses
only its uncommitted transaction. ``synchronous=NORMAL`` is durable against process crashes (what
the tests exercise); only an OS crash or power loss may lose the last commits.
"""

from __future__ import annotations

import re
import sqlite3
from pathlib import Path
from typing import Literal

from core.errors import CorruptStore, StoreError

APPLICATION_ID = 0x52484D4D  # "RHMM": RoboHarness memory

_V1 = """
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE encoders(
    id INTEGER PRIMARY KEY,
    kind TEXT NOT NULL CHECK (kind IN ('text', 'visual')),
    name TEXT NOT NULL, version TEXT NOT NULL, dim INTEGER NOT NULL CHECK (dim > 0),
    UNIQUE (kind, name, version));
CREATE TABLE instructions(
    id INTEGER PRIMARY KEY,
    text TEXT NOT NULL UNIQUE,
    encoder_id INTEGER NOT NULL REFERENCES encoders(id),
    embedding BLOB NOT NULL);
CREATE TABLE trajectories(
    id INTEGER PRIMARY KEY,
    policy TEXT NOT NULL, instruction TEXT NOT NULL, skill TEXT NOT NULL,
    success INTEGER NOT NULL CHECK (success IN (0, 1)),
    scene TEXT NOT NULL, objects TEXT NOT NULL, perturbation TEXT NOT NULL,
    context_json TEXT NOT NULL,
    is_bridge INTEGER NOT NULL CHECK (is_bridge IN (0, 1)),
    duration_s REAL, n_nodes INTEGER NOT NULL CHECK (n_nodes > 0), created_at REAL NOT NULL);
CREATE INDEX trajectories_policy ON trajectories(policy, success);
CREATE TABLE nodes(
    id INTEGER PRIMARY KEY,
    trajectory_id INTEGER NOT NULL REFERENCES trajectories(id) ON DELETE CASCADE,
    step_index INTEGER NOT NULL CHECK (step_index >= 0),
    instruction_id INTEGER NOT NULL REFERENCES instructions(id),
    t REAL NOT NULL,
    robot_state BLOB NOT NULL,
    image_png BLOB, image_path TEXT,
    visual_encoder_id INTEGER REFERENCES encoders(id),
    visual_embedding BLOB,
    -- Links are plain columns, not foreign keys: a self-referencing FK needs an index per link
    -- column or every insert scans the table. MemoryStore.integrity() verifies them.
    prev_id INTEGER, next_id INTEGER,
    extra_json TEXT NOT NULL,
    UNIQUE (trajectory_id, step_index));
CREATE INDEX nodes_instruction ON nodes(instruction_id);
-- A policy bank M_i is the nodes of policy i's trajectories.
CREATE VIEW policy_banks AS
    SELECT t.policy AS policy, t.success AS success, t.skill AS skill, n.*
    FROM nodes n JOIN trajectories t ON t.id = n.trajectory_id;
"""

# v2: execution statistics, kept in step with trajectories inside the same transaction.
# Backfilled from the trajectories a v1 file already holds.
_V2 = """
CREATE TABLE stats(
    policy TEXT NOT NULL, skill TEXT NOT NULL, scene TEXT NOT NULL, objects TEXT NOT NULL,
    perturbation TEXT NOT NULL,
    successes INTEGER NOT NULL DEFAULT 0, failures INTEGER NOT NULL DEFAULT 0,
    duration_n INTEGER NOT NULL DEFAULT 0, duration_sum REAL NOT NULL DEFAULT 0,
    duration_sq_sum REAL NOT NULL DEFAULT 0, updated_at REAL NOT NULL,
    PRIMARY KEY (policy, skill, scene, objects, perturbation));
INSERT INTO stats(policy, skill, scene, objects, perturbation, successes, failures,
                  duration_n, duration_sum, duration_sq_sum, updated_at)
    SELECT policy, skill, scene, objects, perturbation, SUM(success), SUM(1 - success),
           COUNT(duration_s), COALESCE(SUM(duration_s), 0), COALESCE(SUM(duration_s * duration_s), 0),
           MAX(created_at)
    FROM trajectories GROUP BY policy, skill, scene, objects, perturbation;
"""

# v3: an idempotency key per imported rollout (a recording's content hash, a seed rollout's plan
# entry), unique: the key is written in the trajectory's own transaction, so an import killed at any
# point and run again adds each rollout once. Rollouts recorded live carry none (NULL: never unique).
_V3 = """
ALTER TABLE trajectories ADD COLUMN content_key TEXT;
CREATE UNIQUE INDEX trajectories_content_key ON trajectories(content_key) WHERE content_key IS NOT NULL;
"""

MIGRATIONS: tuple[str, ...] = (_V1, _V2, _V3)
SCHEMA_VERSION = len(MIGRATIONS)
# Every table, each after the tables it references: the order a bank is copied in (memory_store/copy.py).
TABLES: tuple[str, ...] = ("meta", "encoders", "instructions", "trajectories", "nodes", "stats")

Dialect = Literal["sqlite", "postgresql"]

# SQLite type words -> PostgreSQL, applied to whole words outside comments (see the module docstring).
_POSTGRES_TYPES = ((re.compile(r"\bINTEGER PRIMARY KEY\b"), "BIGINT GENERATED BY DEFAULT AS IDENTITY PRIMARY KEY"),
                   (re.compile(r"\bBLOB\b"), "BYTEA"),
                   (re.compile(r"\bREAL\b"), "DOUBLE PRECISION"))


def render(script: str, dialect: Dialect) -> list[str]:
    """A migration script as the statements of one dialect, in order."""
    statements = _statements(script)
    if dialect == "sqlite":
        return statements
    if dialect != "postgresql":
        raise ValueError(f"unknown SQL dialect {dialect!r}")
    out = []
    for statement in statements:
        for pattern, replacement in _POSTGRES_TYPES:
            statement = pattern.sub(replacement, statement)
        out.append(statement)
    return out


def _not_a_database(path: Path, exc: sqlite3.DatabaseError) -> CorruptStore:
    return CorruptStore(
        f"{path} is not a SQLite database ({exc}); refusing to open or overwrite it. "
        "Move it away or choose another --db path.",
        details={"path": str(path)},
    )


def connect(path: Path, *, migrate_to: int = SCHEMA_VERSION, readonly: bool = False) -> sqlite3.Connection:
    """Open (creating if absent) a memory database, verify it is ours and intact, migrate it."""
    path = Path(path)
    existed = path.exists() and path.stat().st_size > 0
    # The file is never opened except through SQLite: closing any other descriptor of it would drop every
    # POSIX lock this process holds on it, the other connections' too — another process then sees the
    # database unused, checkpoints and deletes its WAL under them ("disk I/O error" with two eval workers).
    if not existed and readonly:
        raise StoreError(f"no memory database at {path}", details={"path": str(path)})
    path.parent.mkdir(parents=True, exist_ok=True)
    uri = f"file:{path}?mode=ro" if readonly else f"file:{path}"
    try:
        conn = sqlite3.connect(uri, uri=True, isolation_level=None, check_same_thread=False, timeout=30.0)
    except sqlite3.Error as exc:
        raise StoreError(f"cannot open memory database {path}: {exc}") from exc
    try:
        try:
            conn.execute("PRAGMA schema_version").fetchone()  # reads the header: nothing is written
        except sqlite3.OperationalError:
            raise  # locked or I/O: says nothing about the file (handled below)
        except sqlite3.DatabaseError as exc:
            raise _not_a_database(path, exc) from exc
        _verify(conn, path, existed)
        conn.execute("PRAGMA foreign_keys = ON")
        conn.execute("PRAGMA busy_timeout = 30000")
        if not readonly:
            mode = conn.execute("PRAGMA journal_mode").fetchone()[0]
            if str(mode).lower() != "wal":
                mode = conn.execute("PRAGMA journal_mode = WAL").fetchone()[0]
            if str(mode).lower() != "wal":
                raise StoreError(f"could not switch {path} to WAL journal mode (got {mode})")
            conn.execute("PRAGMA synchronous = NORMAL")
            _migrate(conn, path, migrate_to)
    except sqlite3.OperationalError as exc:  # locked, I/O: the file may be fine, the operation failed
        conn.close()
        raise StoreError(f"cannot open memory database {path}: {exc}", details={"path": str(path)}) from exc
    except sqlite3.DatabaseError as exc:
        conn.close()
        raise CorruptStore(f"{path} is damaged or not a RoboHarness memory file: {exc}",
                           details={"path": str(path)}) from exc
    except BaseException:
        conn.close()
        raise
    return conn


def _verify(conn: sqlite3.Connection, path: Path, existed: bool) -> None:
    app_id = conn.execute("PRAGMA application_id").fetchone()[0]
    version = conn.execute("PRAGMA user_version").fetchone()[0]
    n_objects = conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()[0]
    if existed and app_id != APPLICATION_ID and not (app_id == 0 and version == 0 and n_objects == 0):
        raise CorruptStore(
            f"{path} is a SQLite database of another application (application_id={app_id:#x}, "
            f"{n_objects} schema objects), not a RoboHarness memory; refusing to use or overwrite it.",
            details={"path": str(path), "application_id": app_id},
        )
    if version > SCHEMA_VERSION:
        raise StoreError(
            f"{path} has schema version {version}, newer than this RoboHarness understands "
            f"({SCHEMA_VERSION}); upgrade RoboHarness rather than downgrade the file.",
            details={"path": str(path), "schema_version": version},
        )
    if existed:
        check = conn.execute("PRAGMA quick_check").fetchall()
        if [tuple(r) for r in check] != [("ok",)]:
            raise CorruptStore(
                f"{path} failed SQLite's integrity check: {'; '.join(str(r[0]) for r in check[:5])}",
                details={"path": str(path)},
            )


def _migrate(conn: sqlite3.Connection, path: Path, target: int) -> None:
    version = conn.execute("PRAGMA user_version").fetchone()[0]
    while version < target:
        script = MIGRATIONS[version]
        conn.execute("BEGIN IMMEDIATE")
        try:
            # Re-read inside the lock: another process may have migrated meanwhile.
            if conn.execute("PRAGMA user_version").fetchone()[0] != version:
                conn.execute("ROLLBACK")
                version = conn.execute("PRAGMA user_version").fetchone()[0]
                continue
            for statement in render(script, "sqlite"):
                conn.execute(statement)
            conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            conn.execute(f"PRAGMA user_version = {version + 1}")
            conn.execute("COMMIT")
        except BaseException:
            conn.execute("ROLLBACK")
            raise
        version += 1


def _statements(script: str) -> list[str]:
    """Split a migration script into statements (executescript would commit implicitly)."""
    out, buf = [], []
    for line in script.splitlines():
        if line.strip().startswith("--"):
            continue
        buf.append(line)
        joined = "\n".join(buf)
        if sqlite3.complete_statement(joined):
            out.append(joined.strip())
            buf = []
    if "".join(buf).strip():
        raise StoreError("incomplete statement in a migration script")
    return out
