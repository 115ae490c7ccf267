"""Helpers for the memory tests: synthetic trajectory records, encoders of known dimension, and the
``bank`` fixture that runs a test once on a SQLite file and once on a PostgreSQL bank (a fresh schema
of the session's throw-away cluster)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from memory_store.encoders import PrecomputedEncoder
from memory_store.records import NodeRecord, TrajectoryRecord

SYN_TEXT = PrecomputedEncoder("text", "synthetic-text", "t1", 32)
SYN_VIS = PrecomputedEncoder("visual", "synthetic-vis", "v1", 16)


def make_record(rng: np.random.Generator, policy: str = "tamp", instruction: str = "put the bowl on the plate",
                n: int = 12, success: bool = True, image: bool = False, **context: object) -> TrajectoryRecord:
    nodes = [NodeRecord(instruction, rng.normal(size=16).astype(np.float32),
                        rng.integers(0, 255, (32, 32, 3), dtype=np.uint8) if image else None, 0.05 * i, {"i": i})
             for i in range(n)]
    return TrajectoryRecord(policy, instruction, "pick_place", nodes, success,
                            dict(context) or {"scene": "kitchen", "objects": ["bowl", "plate"]}, duration_s=0.05 * n)


def db_files(path: Path) -> list[Path]:
    return [Path(f"{path}{s}") for s in ("", "-wal", "-shm", ".text.faiss", ".text.json")]


@pytest.fixture(params=["sqlite", "postgresql"])
def bank(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """Where a test's memory bank lives: a SQLite path or a PostgreSQL URL (as a string, like the CLI's)."""
    if request.param == "sqlite":
        return str(tmp_path / "m.sqlite")
    return request.getfixturevalue("pg_cluster").new_bank_url("test")
