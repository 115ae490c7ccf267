"""Opening files: ours are migrated, foreign or damaged ones are refused and left untouched."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from core.errors import CorruptStore, StoreError
from memory_store import schema
from memory_store.db import MemoryStore
from tests.memory_store.conftest import SYN_TEXT, SYN_VIS, make_record


def test_new_file_gets_application_id_wal_and_latest_schema(tmp_path):
    conn = schema.connect(tmp_path / "m.sqlite")
    assert conn.execute("PRAGMA application_id").fetchone()[0] == schema.APPLICATION_ID
    assert conn.execute("PRAGMA user_version").fetchone()[0] == schema.SCHEMA_VERSION
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert conn.execute("PRAGMA foreign_keys").fetchone()[0] == 1
    conn.close()


def test_text_file_is_refused_and_not_overwritten(tmp_path):
    path = tmp_path / "notes.sqlite"
    path.write_text("my precious notes\n" * 100)
    before = path.read_bytes()
    with pytest.raises(CorruptStore, match="not a SQLite database"):
        MemoryStore(path, SYN_TEXT, SYN_VIS)
    assert path.read_bytes() == before


def test_foreign_sqlite_database_is_refused_and_not_modified(tmp_path):
    path = tmp_path / "other.sqlite"
    other = sqlite3.connect(path)
    other.execute("CREATE TABLE customers(id INTEGER PRIMARY KEY, name TEXT)")
    other.execute("INSERT INTO customers(name) VALUES ('ada')")
    other.commit()
    other.close()
    before = path.read_bytes()
    with pytest.raises(CorruptStore, match="another application"):
        MemoryStore(path, SYN_TEXT, SYN_VIS)
    assert path.read_bytes() == before


def test_damaged_database_is_refused_with_a_clear_message(tmp_path):
    path = tmp_path / "m.sqlite"
    rng = np.random.default_rng(0)
    with MemoryStore(path, SYN_TEXT, SYN_VIS) as store:
        for _ in range(30):
            store.add_trajectory(make_record(rng), text_embeddings={"put the bowl on the plate": np.ones(32)},
                                 visual_embeddings=rng.normal(size=(12, 16)))
    conn = sqlite3.connect(path)
    conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    conn.close()
    data = bytearray(path.read_bytes())
    page = 4096
    assert len(data) > 6 * page
    data[3 * page + 100: 5 * page] = b"\xa5" * (2 * page - 100)  # overwrite the middle of b-tree pages
    path.write_bytes(bytes(data))
    damaged = path.read_bytes()
    with pytest.raises(CorruptStore) as info:
        MemoryStore(path, SYN_TEXT, SYN_VIS)
    assert str(path) in info.value.message
    assert path.read_bytes() == damaged


def test_newer_schema_version_is_refused(tmp_path):
    path = tmp_path / "m.sqlite"
    schema.connect(path).close()
    conn = sqlite3.connect(path)
    conn.execute(f"PRAGMA user_version = {schema.SCHEMA_VERSION + 1}")
    conn.close()
    with pytest.raises(StoreError, match="newer"):
        schema.connect(path)


def test_v1_file_migrates_to_v2_with_statistics_backfilled(tmp_path):
    path = tmp_path / "m.sqlite"
    schema.connect(path, migrate_to=1).close()
    conn = sqlite3.connect(path)
    conn.execute("INSERT INTO encoders(kind, name, version, dim) VALUES ('text', 'x', '1', 2)")
    conn.execute("INSERT INTO instructions(text, encoder_id, embedding) VALUES ('g', 1, x'00')")
    for success, duration in ((1, 2.0), (0, 4.0), (1, None)):
        conn.execute("""INSERT INTO trajectories(policy, instruction, skill, success, scene, objects, perturbation,
                        context_json, is_bridge, duration_s, n_nodes, created_at)
                        VALUES ('tamp', 'g', 'pick', ?, 's', 'o', 'none', '{}', 0, ?, 1, 0)""", (success, duration))
    conn.commit()
    conn.close()
    conn = schema.connect(path, migrate_to=2)
    assert conn.execute("PRAGMA user_version").fetchone()[0] == 2
    row = conn.execute("SELECT successes, failures, duration_n, duration_sum FROM stats").fetchone()
    assert tuple(row) == (2, 1, 2, 6.0)
    conn.close()


def test_v2_file_migrates_to_v3_with_a_unique_content_key(tmp_path):
    """The rows a v2 file holds keep no key (NULL, never unique); a key given twice is refused."""
    path = tmp_path / "m.sqlite"
    schema.connect(path, migrate_to=2).close()
    conn = schema.connect(path)
    assert conn.execute("PRAGMA user_version").fetchone()[0] == 3 == schema.SCHEMA_VERSION
    conn.execute("INSERT INTO encoders(kind, name, version, dim) VALUES ('text', 'x', '1', 2)")
    row = """INSERT INTO trajectories(policy, instruction, skill, success, scene, objects, perturbation, context_json,
             is_bridge, duration_s, n_nodes, created_at, content_key) VALUES ('p', 'g', 'k', 1, 's', 'o', 'none', '{}',
             0, 1.0, 1, 0, ?)"""
    conn.execute(row, (None,))
    conn.execute(row, (None,))
    conn.execute(row, ("recording:abc",))
    with pytest.raises(sqlite3.IntegrityError):
        conn.execute(row, ("recording:abc",))
    conn.close()


def test_opening_a_second_connection_keeps_the_first_ones_lock(tmp_path):
    """POSIX drops all of a process's locks on a file when any descriptor of it closes. Opening the store a
    second time in a process must not do that to the first connection: another process closing its own
    connection would then think the database unused and delete the WAL under the first (two eval workers
    saw "disk I/O error")."""
    import subprocess
    import sys

    from memory_store import schema

    path = tmp_path / "memory.sqlite"
    first = schema.connect(path)
    schema.connect(path).close()
    writer = ("import sqlite3, sys; c = sqlite3.connect(sys.argv[1]); "
              "c.execute('INSERT INTO meta(key, value) VALUES (\\'probe\\', \\'1\\')'); c.commit(); c.close()")
    subprocess.run([sys.executable, "-c", writer, str(path)], check=True)
    assert (tmp_path / "memory.sqlite-wal").exists() and (tmp_path / "memory.sqlite-shm").exists()
    assert first.execute("SELECT value FROM meta WHERE key = 'probe'").fetchone() == ("1",)
    first.close()
