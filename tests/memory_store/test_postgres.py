"""Opening a PostgreSQL bank: ours are created and migrated, foreign or newer ones refused and left
untouched; the URL's schema, the password kept out of messages, the default location's precedence."""

from __future__ import annotations

import numpy as np
import psycopg
import pytest

from core.errors import CorruptStore, InvalidInput, StoreError
from lab.pg_cluster import _free_port
from memory_store import default_location, schema
from memory_store.db import MemoryStore
from memory_store.postgres import PostgresBackend, redact, split_url, with_schema
from tests.memory_store.conftest import SYN_TEXT, SYN_VIS, make_record


def _raw(url: str) -> psycopg.Connection:
    base, name = split_url(url)
    conn = psycopg.connect(base, autocommit=True)
    conn.execute(f'CREATE SCHEMA IF NOT EXISTS "{name}"')
    conn.execute(f'SET search_path TO "{name}"')
    return conn


def test_a_new_bank_gets_its_identity_row_and_the_latest_schema(pg_cluster):
    url = pg_cluster.new_bank_url()
    backend = PostgresBackend(url)
    assert backend.conn.execute("SELECT application, schema_version FROM roboharness_memory").fetchall() == [
        ("roboharness-memory", schema.SCHEMA_VERSION)]
    kinds = dict(backend.conn.execute(
        """SELECT column_name, data_type FROM information_schema.columns
           WHERE table_schema = current_schema() AND table_name = 'nodes'""").fetchall())
    assert kinds["id"] == "bigint" and kinds["robot_state"] == "bytea" and kinds["t"] == "double precision"
    assert backend.engine_problems() == []
    backend.close()


def test_a_schema_of_another_application_is_refused_and_not_modified(pg_cluster):
    url = pg_cluster.new_bank_url()
    with _raw(url) as conn:
        conn.execute("CREATE TABLE customers(id INTEGER PRIMARY KEY, name TEXT)")
        conn.execute("INSERT INTO customers VALUES (1, 'ada')")
    with pytest.raises(CorruptStore, match="another application"):
        MemoryStore(url, SYN_TEXT, SYN_VIS)
    with _raw(url) as conn:
        tables = [r[0] for r in conn.execute("SELECT tablename FROM pg_tables WHERE schemaname = current_schema()")]
        assert tables == ["customers"]
        assert conn.execute("SELECT name FROM customers").fetchall() == [("ada",)]


def test_a_newer_schema_version_is_refused(pg_cluster):
    url = pg_cluster.new_bank_url()
    PostgresBackend(url).close()
    with _raw(url) as conn:
        conn.execute("UPDATE roboharness_memory SET schema_version = schema_version + 1")
    with pytest.raises(StoreError, match="newer"):
        PostgresBackend(url)


def test_a_v1_bank_migrates_to_the_current_version_with_statistics_backfilled(pg_cluster):
    url = pg_cluster.new_bank_url()
    PostgresBackend(url, migrate_to=1).close()
    with _raw(url) as conn:
        conn.execute("INSERT INTO encoders(kind, name, version, dim) VALUES ('text', 'x', '1', 2)")
        conn.execute("INSERT INTO instructions(text, encoder_id, embedding) VALUES ('g', 1, '\\x00')")
        for success, duration in ((1, 2.0), (0, 4.0), (1, None)):
            conn.execute(
                """INSERT INTO trajectories(policy, instruction, skill, success, scene, objects, perturbation,
                            context_json, is_bridge, duration_s, n_nodes, created_at)
                            VALUES ('tamp', 'g', 'pick', %s, 's', 'o', 'none', '{}', 0, %s, 1, 0)""",
                (success, duration),
            )
    backend = PostgresBackend(url)
    assert backend.conn.execute("SELECT schema_version FROM roboharness_memory").fetchone()[0] == schema.SCHEMA_VERSION
    row = backend.conn.execute("SELECT successes, failures, duration_n, duration_sum FROM stats").fetchone()
    assert tuple(row) == (2, 1, 2, 6.0)
    backend.close()


def test_banks_in_two_schemas_of_one_database_are_apart(pg_cluster):
    rng = np.random.default_rng(0)
    a = pg_cluster.new_bank_url()
    b = with_schema(a, "another_bank")
    with MemoryStore(a, SYN_TEXT, SYN_VIS) as one, MemoryStore(b, SYN_TEXT, SYN_VIS) as two:
        one.add_trajectory(make_record(rng, n=3), text_embeddings={"put the bowl on the plate": np.ones(32)},
                           visual_embeddings=rng.normal(size=(3, 16)))
        assert one.counts()["trajectories"] == 1 and two.counts()["trajectories"] == 0


def test_the_url_names_the_schema_and_messages_never_show_the_password():
    assert split_url("postgresql://u:pw@h:5/db?schema=bank_a&sslmode=disable") == (
        "postgresql://u:pw@h:5/db?sslmode=disable", "bank_a")
    assert split_url("postgresql://h/db") == ("postgresql://h/db", "public")
    assert with_schema("postgresql://h/db?schema=x&sslmode=disable", "y") == "postgresql://h/db?sslmode=disable&schema=y"
    assert redact("postgresql://u:secret@h/db") == "postgresql://u:***@h/db"
    with pytest.raises(InvalidInput) as info:
        split_url("postgresql://h/db?schema=Robert'); DROP TABLE")
    assert info.value.field == "schema"


def test_an_unreachable_server_is_a_clear_store_error_without_the_password():
    url = f"postgresql://someone:secret@127.0.0.1:{_free_port()}/db?connect_timeout=2"
    with pytest.raises(StoreError, match="cannot connect to the memory database") as info:
        MemoryStore(url, SYN_TEXT, SYN_VIS)
    assert "secret" not in info.value.message and "***" in info.value.message


def test_the_memory_url_comes_before_the_sqlite_path(monkeypatch, tmp_path):
    monkeypatch.setenv("ROBOHARNESS_MEMORY_DB", str(tmp_path / "m.sqlite"))
    monkeypatch.delenv("ROBOHARNESS_MEMORY_URL", raising=False)
    assert str(default_location()) == str(tmp_path / "m.sqlite")
    monkeypatch.setenv("ROBOHARNESS_MEMORY_URL", "postgresql://h/db")
    assert default_location() == "postgresql://h/db"
    monkeypatch.setenv("ROBOHARNESS_MEMORY_URL", "mysql://h/db")
    with pytest.raises(InvalidInput) as info:
        default_location()
    assert info.value.field == "ROBOHARNESS_MEMORY_URL"
