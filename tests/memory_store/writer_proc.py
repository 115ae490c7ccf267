"""A separate writer process for the reliability tests (run with ``python -m``).

    loop DB        add trajectories forever, printing "committed <id>" after each commit
    pause DB N     commit N trajectories, then stop inside the next one's transaction (after its nodes
                   are inserted, before it commits), print "mid", and wait on stdin
    import DB DIR N  import the recordings of DIR (lab.seed.import_recordings); after the N-th rollout's
                   commit, before the import goes on (where it once wrote its done-marker in a second
                   step), print "between" and wait on stdin
"""

from __future__ import annotations

import sys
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


if __name__ == "__main__":
    main(sys.argv[1:])
