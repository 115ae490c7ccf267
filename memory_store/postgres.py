"""The PostgreSQL backend: one memory bank shared by many eval workers on several machines.

``postgresql://USER[:PASSWORD]@HOST[:PORT]/DATABASE[?schema=NAME&...]``: the bank's tables live in
the PostgreSQL schema NAME (default ``public``; created when missing), so one database can hold
several banks (an evaluation gives each ablation its own). Every other query parameter goes to libpq.

**Identity and migrations.** A bank is a schema holding the table ``roboharness_memory`` (one row:
the application and the schema version). A schema with other tables and no such row belongs to
another application and is refused, untouched; a newer schema version is refused. The tables are
memory_store/schema.py's migrations rendered for PostgreSQL, each in its own transaction (DDL is
transactional here, so a crash mid-migration leaves the previous version).

**Writes.** A write is one transaction that first takes a transaction-scoped advisory lock of the
bank: writers queue for the milliseconds an insert takes (embeddings are computed before), ids are
handed out in commit order, and so a reader's high-water-mark catch-up (faiss index, node cache)
can never skip a row that an earlier id committed later. A writer killed mid-transaction loses only
that transaction: PostgreSQL rolls it back when the connection drops, and the lock goes with it.

**Reads** run in autocommit, each statement on its own snapshot. The change token is the largest
node and instruction ids plus the generation: all the in-process indices depend on.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path
from typing import Any
from urllib.parse import parse_qsl, urlencode, urlsplit, urlunsplit

from core.errors import CorruptStore, InvalidInput, StoreError
from memory_store import schema
from memory_store.schema import Dialect

APPLICATION = "roboharness-memory"
LOCK_CLASS = 0x5248  # "RH": first key of the bank's advisory lock (the second is the schema's hash)
LOCK_TIMEOUT = "60s"  # as long as SQLite's busy timeout would wait, twice over
POSTGRES_SCHEMES = ("postgresql://", "postgres://")
_SCHEMA_NAME = re.compile(r"[a-z_][a-z0-9_]{0,62}")


def is_postgres_url(location: object) -> bool:
    return isinstance(location, str) and location.startswith(POSTGRES_SCHEMES)


def split_url(url: str) -> tuple[str, str]:
    """(libpq URL without our ``schema`` parameter, schema name)."""
    parts = urlsplit(url)
    query = parse_qsl(parts.query, keep_blank_values=True)
    names = [v for k, v in query if k == "schema"]
    name = names[-1] if names else "public"
    if not _SCHEMA_NAME.fullmatch(name):
        raise InvalidInput(f"schema {name!r} in the memory URL must be lower-case letters, digits and '_' "
                           "(at most 63, not starting with a digit)", field="schema")
    rest = urlencode([(k, v) for k, v in query if k != "schema"])
    return urlunsplit((parts.scheme, parts.netloc, parts.path, rest, parts.fragment)), name


def with_schema(url: str, name: str) -> str:
    """The same server and database, another bank (schema)."""
    base, _ = split_url(url)
    split_url(f"{base}?schema={name}")  # validates the name
    sep = "&" if urlsplit(base).query else "?"
    return f"{base}{sep}schema={name}"


def redact(url: str) -> str:
    """The URL with its password (if any) hidden: what logs and error messages show."""
    parts = urlsplit(url)
    if parts.password is None:
        return url
    netloc = parts.netloc.replace(f":{parts.password}@", ":***@", 1)
    return urlunsplit((parts.scheme, netloc, parts.path, parts.query, parts.fragment))


@lru_cache(maxsize=512)
def _translate(sql: str) -> str:
    """SQLite placeholders (``?``, ``:name``) as psycopg's (``%s``, ``%(name)s``); literal % doubled."""
    sql = sql.replace("%", "%%").replace("?", "%s")
    return re.sub(r"(?<![:\w]):([A-Za-z_]\w*)", r"%(\1)s", sql)


class PgConnection:
    """The part of a DB-API connection the store uses, over psycopg, with SQLite's placeholders."""

    def __init__(self, raw: Any) -> None:
        self.raw = raw

    def execute(self, sql: str, params: Sequence[Any] | dict[str, Any] | None = None) -> Any:
        if params is None:
            return self.raw.execute(sql)
        return self.raw.execute(_translate(sql), params)

    def executemany(self, sql: str, rows: Sequence[Sequence[Any]]) -> Any:
        cur = self.raw.cursor()
        cur.executemany(_translate(sql), rows)
        return cur


class PostgresBackend:
    dialect: Dialect = "postgresql"
    local_path: Path | None = None

    def __init__(self, url: str, *, migrate_to: int = schema.SCHEMA_VERSION) -> None:
        import psycopg

        conninfo, self.schema = split_url(url)
        self.location = redact(url)
        try:
            raw = psycopg.connect(conninfo, autocommit=True, connect_timeout=30)
        except psycopg.Error as exc:
            raise StoreError(f"cannot connect to the memory database {self.location}: {exc}".strip(),
                             details={"url": self.location}) from exc
        self.conn = PgConnection(raw)
        try:
            raw.execute(f"SET lock_timeout = '{LOCK_TIMEOUT}'")
            raw.execute(f'SET search_path TO "{self.schema}"')
            self._open(migrate_to)
        except psycopg.Error as exc:
            raw.close()
            raise StoreError(f"cannot open the memory bank {self.location}: {exc}",
                             details={"url": self.location}) from exc
        except BaseException:
            raw.close()
            raise

    @contextmanager
    def write(self) -> Iterator[PgConnection]:
        with self.conn.raw.transaction():
            self.conn.raw.execute("SELECT pg_advisory_xact_lock(%s, hashtext(current_schema()))", (LOCK_CLASS,))
            yield self.conn

    def change_token(self) -> object:
        return self.conn.execute(
            """SELECT (SELECT COALESCE(MAX(id), 0) FROM nodes), (SELECT COALESCE(MAX(id), 0) FROM instructions),
                      (SELECT value FROM meta WHERE key = 'generation')""").fetchone()

    def engine_problems(self) -> list[str]:
        # Foreign keys are enforced on every statement (never deferred, never switched off) and pages
        # carry no application-level damage check to run: what remains is our own identity row.
        rows = self.conn.execute("SELECT application FROM roboharness_memory").fetchall()
        return [] if [tuple(r) for r in rows] == [(APPLICATION,)] else [f"identity rows {rows!r}"]

    def close(self) -> None:
        self.conn.raw.close()

    # ---- opening ---------------------------------------------------------------------------
    def _open(self, target: int) -> None:
        # Read first, lock only to create or migrate: opening must not wait for another writer.
        version = self._identify(create=False)
        raw = self.conn.raw
        while version is None or version < target:
            with raw.transaction():
                raw.execute("SELECT pg_advisory_xact_lock(%s, hashtext(%s))", (LOCK_CLASS, self.schema))
                raw.execute(f'CREATE SCHEMA IF NOT EXISTS "{self.schema}"')
                # Re-read under the lock: another process may have created or migrated it meanwhile.
                version = self._identify(create=True)
                if version is not None and version < target:
                    for statement in schema.render(schema.MIGRATIONS[version], "postgresql"):
                        raw.execute(statement)
                    version += 1
                    raw.execute("UPDATE roboharness_memory SET schema_version = %s", (version,))

    def _identify(self, *, create: bool) -> int | None:
        """The bank's schema version; None when the schema holds no bank yet (created if ``create``)."""
        raw = self.conn.raw
        tables = [r[0] for r in raw.execute(
            "SELECT tablename FROM pg_tables WHERE schemaname = %s ORDER BY tablename", (self.schema,))]
        if "roboharness_memory" not in tables:
            if tables:
                raise CorruptStore(
                    f"schema {self.schema!r} of {self.location} holds tables of another application "
                    f"({', '.join(tables[:5])}{', ...' if len(tables) > 5 else ''}), not a RoboHarness memory; "
                    "refusing to use or change it. Name another schema (?schema=NAME in the URL).",
                    details={"url": self.location, "schema": self.schema})
            if not create:
                return None
            raw.execute("CREATE TABLE roboharness_memory(application TEXT NOT NULL, schema_version INTEGER NOT NULL)")
            raw.execute("INSERT INTO roboharness_memory VALUES (%s, 0)", (APPLICATION,))
            return 0
        rows = raw.execute("SELECT application, schema_version FROM roboharness_memory").fetchall()
        if len(rows) != 1 or rows[0][0] != APPLICATION:
            raise CorruptStore(f"schema {self.schema!r} of {self.location} has a damaged identity table "
                               f"roboharness_memory ({rows[:3]!r}); refusing to use it.",
                               details={"url": self.location, "schema": self.schema})
        version = int(rows[0][1])
        if version > schema.SCHEMA_VERSION:
            raise StoreError(
                f"the memory bank {self.location} (schema {self.schema!r}) has schema version {version}, newer "
                f"than this RoboHarness understands ({schema.SCHEMA_VERSION}); upgrade RoboHarness.",
                details={"url": self.location, "schema_version": version})
        return version
