"""A separate writer process for the reliability tests (run with ``python -m``).

    loop DB        add trajectories forever, printing "committed <id>" after each commit
    pause DB N     commit N trajectories, then stop inside the next one's transaction (after its nodes
                   are inserted, before it commits), print "mid", and wait on stdin
"""

from __future__ import annotations

import sys

import numpy as np

import memory_store.stats as stats_mod
from memory_store.db import MemoryStore
from tests.memory_store.conftest import SYN_TEXT, SYN_VIS, make_record


def main(argv: list[str]) -> None:
    mode, path = argv[0], argv[1]
    rng = np.random.default_rng(0)
    store = MemoryStore(path, SYN_TEXT, SYN_VIS)
    emb = {f"task {i}": rng.normal(size=SYN_TEXT.dim) for i in range(5)}
    count = 0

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
