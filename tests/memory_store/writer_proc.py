"""A separate writer process for the reliability tests (run with ``python -m``).

    loop DB        add trajectories forever, printing "committed <id>" after each commit
    pause DB N     commit N trajectories, then stop inside the next one's transaction (after its nodes
                   are inserted, before it commits), print "mid", and wait on stdin
    count DB N K   print "ready", wait for a line on stdin (so several writers start together), add N
                   trajectories of writer K into two shared statistics cells, then print
                   "done <JSON tally of (scene, success) -> count>"
    import DB DIR N  import the recordings of DIR (lab.seed.import_recordings); after the N-th rollout's
                   commit, before the import goes on (where it once wrote its done-marker in a second
                   step), print "between" and wait on stdin

DB is a SQLite path or a PostgreSQL URL.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

import memory_store.stats as stats_mod
from memory_store.db import MemoryStore
from tests.memory_store.conftest import SYN_TEXT, SYN_VIS, make_record


def _import(path: str, folder: Path, stop_after: int) -> None:
    """Import with the real encoders (an import embeds what it stores), holding after a commit."""
    from lab.seed import import_recordings
    from memory_store.encoders import SceneCNNEncoder, shared_text_encoder

    store = MemoryStore(path, shared_text_encoder(), SceneCNNEncoder())
    real_add = store.add_trajectory
    done = 0

    def add_then_hold(*args, **kwargs):  # type: ignore[no-untyped-def]
        nonlocal done
        tid = real_add(*args, **kwargs)
        done += 1
        print(f"committed {tid}", flush=True)
        if done == stop_after:
            print("between", flush=True)
            sys.stdin.readline()  # the parent kills us here: committed, the import not yet told
        return tid

    store.add_trajectory = add_then_hold  # type: ignore[method-assign]
    import_recordings(store, folder)


def main(argv: list[str]) -> None:
    mode, path = argv[0], argv[1]
    rng = np.random.default_rng(0)
    count = 0
    if mode == "import":
        _import(path, Path(argv[2]), int(argv[3]))
        return
    store = MemoryStore(path, SYN_TEXT, SYN_VIS)
    emb = {f"task {i}": rng.normal(size=SYN_TEXT.dim) for i in range(5)}

    def add() -> int:
        instr = f"task {rng.integers(5)}"
        n = int(rng.integers(20, 200))
        rec = make_record(rng, instruction=instr, n=n, success=bool(rng.integers(2)))
        return store.add_trajectory(rec, text_embeddings={instr: emb[instr]},
                                    visual_embeddings=rng.normal(size=(n, SYN_VIS.dim)))

    if mode == "count":
        return write_counted(store, int(argv[2]), int(argv[3]))
    if mode == "loop":
        while True:
            tid = add()
            print(f"committed {tid}", flush=True)
    limit = int(argv[2])
    for _ in range(limit):
        print(f"committed {add()}", flush=True)
        count += 1
    real_record = stats_mod.record

    def hold(*args, **kwargs):
        print("mid", flush=True)
        sys.stdin.readline()  # the parent kills us here, inside the open transaction
        return real_record(*args, **kwargs)

    stats_mod.record = hold
    add()
    print("committed-late", flush=True)


def write_counted(store: MemoryStore, n: int, writer: int) -> None:
    rng = np.random.default_rng(100 + writer)
    vec = np.ones(SYN_TEXT.dim)  # every writer's instruction is the same row: they race on inserting it
    tally: Counter[str] = Counter()
    print("ready", flush=True)
    sys.stdin.readline()
    for _ in range(n):
        scene, success = f"scene{int(rng.integers(2))}", bool(rng.integers(2))
        k = int(rng.integers(3, 12))
        rec = make_record(rng, instruction="shared task", n=k, success=success, scene=scene)
        tid = store.add_trajectory(rec, text_embeddings={"shared task": vec},
                                   visual_embeddings=rng.normal(size=(k, SYN_VIS.dim)))
        tally[f"{scene}|{int(success)}"] += 1
        print(f"committed {tid}", flush=True)
    store.close()
    print("done " + json.dumps(tally), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
