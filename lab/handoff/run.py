"""The handoff benchmark in real LIBERO sessions (issue 7): does the bridge close a real A → B gap?

For each ordered pair (``lab.handoff.pairs``: A's subtask, then B's, in a
``roboharness_lh`` scene) and each evaluation seed, A really runs in the scene (the privileged
expert redoes a setup step only where its policy fails, recorded per seed). A's terminal state is
snapshotted (``bridge_handoff_state``) and B then starts from it four ways — the same physical
state for every condition, so outcomes are paired by seed:

- ``direct``   — B starts from A's terminal state;
- ``bridged``  — the Memory Bridge (pairwise-ranking estimator, the paper's) moves the arm first;
- ``nearest``  — the bridge with a plain nearest-neighbour target (the memory state nearest to s_t,
  no progress model): what the ranking model adds;
- ``default``  — B's own default start: the arm servoed back to the episode's initial grip-site pose
  with the hand open, which is where B's training demonstrations started.

B's memory bank is B's own successful rollouts of its subtask from the default start in the same
scene class, on seeds disjoint from the evaluation seeds (``memory_seed_base`` + k). Success is the
simulator's goal predicate (``policies.runner.run_policy``); intervals are Wilson 95%.

Resumable: every finished seed is one JSON line in ``<out>/<pair>.jsonl`` and the bank is a SQLite
file next to it; a rerun skips what is there. ``python -m lab.handoff.run --help``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import InvalidState
from core.paths import WEIGHTS_DIR, data_home
from lab.dev_starts import MEASURE_SEED0
from lab.expert.expert import PrivilegedExpert
from lab.handoff.conditions import go_home, run_conditions
from lab.handoff.pairs import ALL_PAIRS, DEFAULT_ORDER, HandoffPair, SetupStep, get_pair
from lab.handoff.report import CONDITIONS, report_from_records
from lab.report import write_report
from memory_store.db import MemoryStore
from memory_store.encoders import SceneCNNEncoder, shared_text_encoder
from policies.registry import load_policy
from policies.runner import run_policy
from sim.session import create_session
from sim.suites import get_task

Loader = Callable[[str, Any], Any]


def default_loader(name: str, session: Any) -> Any:
    """Agent-facing policies from the registry; ``privileged_expert`` only for setup steps."""
    if name == "privileged_expert":

        return PrivilegedExpert(session)

    return load_policy(name)


def weights_fingerprint(policies: Sequence[str]) -> str:
    """A short hash of the shipped weight files of ``policies`` (those that have one): a run folder's
    results and memory bank belong to one set of weights, and retrained weights start a new run."""
    import hashlib


    h = hashlib.sha256()
    for name in sorted(set(policies)):
        path = WEIGHTS_DIR / f"{name}.pt"
        if path.is_file():
            h.update(name.encode() + hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()[:10]


class PairRunner:
    """One pair in one LIBERO session: setup (A), B's memory bank, the seed loop."""

    def __init__(self, pair: HandoffPair, out_dir: Path, *, load_policy: Loader = default_loader,
                 log: Callable[[str], None] = print, finish_steps: int = 60):

        self.pair, self.load, self.log, self.finish_steps = pair, load_policy, log, finish_steps
        out_dir.mkdir(parents=True, exist_ok=True)
        self.weights = weights_fingerprint([s.policy for s in pair.setup] + [pair.second_policy])
        self.jsonl = out_dir / f"{pair.key}.{self.weights}.jsonl"
        self.store = MemoryStore(out_dir / f"{pair.key}.{self.weights}.memory.db", shared_text_encoder(),
                                 SceneCNNEncoder())
        self.session = create_session(get_task(pair.suite, pair.task), seed=0)
        self.t0 = time.perf_counter()

    def close(self) -> None:
        self.session.close()
        self.store.close()

    def check_weights(self) -> None:
        """Policies load their weight files at every run: if a file changed since this run began (a
        retraining landed), later seeds would measure other weights under this run's name. Stop."""
        now = weights_fingerprint([s.policy for s in self.pair.setup] + [self.pair.second_policy])
        if now != self.weights:

            raise InvalidState(f"weights changed during the run ({self.weights} -> {now}); results so far are in "
                               f"{self.jsonl}; rerun to start a run for the new weights")

    # ---- A: the setup steps, with the expert redoing a failed step -------------------------------
    def _run(self, policy: str, step: SetupStep, **kw: Any) -> Any:

        return run_policy(self.session, self.load(policy, self.session), step.subtask, step.max_steps,
                          record=False, finish_steps=self.finish_steps, **kw)

    def setup(self, seed: int) -> tuple[list[dict[str, Any]], np.ndarray | None]:
        """Reset to ``seed`` and run the setup steps. A step its policy fails is redone by the expert
        (the scene replayed from the reset: the earlier steps are deterministic given the seed).
        Returns the final attempt's per-step records and the home state (None when even the expert
        failed a step)."""
        sources = [s.policy for s in self.pair.setup]
        failed_policies: list[dict[str, Any]] = []
        while True:
            obs = self.session.reset(seed=seed)
            home = np.asarray(obs.robot_state, float).copy()
            records: list[dict[str, Any]] = []
            for k, step in enumerate(self.pair.setup):
                r = self._run(sources[k], step)
                records.append({"step": k, "policy": step.policy, "source": sources[k], "success": bool(r.success),
                                "steps": r.steps, "failure": r.failure_reason})
                if not r.success:
                    break
            else:
                return failed_policies + records, home
            if sources[k] == "privileged_expert":
                return failed_policies + records, None
            failed_policies.append(records[-1])
            sources[k] = "privileged_expert"

    # ---- B's memory bank --------------------------------------------------------------------------
    def build_memory(self, n: int, base: int) -> int:
        """B's successful rollouts from its default start on seeds base, base+1, … (≤ 3n tries);
        each tried seed is noted in the bank, so a rerun continues where it stopped."""

        done = sum(1 for k in range(3 * n) if self.store.get_meta(f"handoff-memory:{base + k}") == "success")
        for k in range(3 * n):
            if done >= n:
                break
            key = f"handoff-memory:{base + k}"
            if self.store.get_meta(key) is not None:
                continue
            self.check_weights()
            setup, home = self.setup(base + k)
            if home is None:
                self.store.set_meta(key, "setup_failed")
                self.log(f"[{self.pair.key}] memory seed {base + k}: setup failed even with the expert ({setup})")
                continue
            go_home(self.session, home)
            r = run_policy(self.session, self.load(self.pair.second_policy, self.session), self.pair.second,
                           self.pair.max_steps, record_images_every=5)
            if r.success and r.trajectory is not None:
                r.trajectory.context["handoff_memory_seed"] = base + k
                self.store.add_trajectory(r.trajectory)
                done += 1
            self.store.set_meta(key, "success" if r.success else "failure")
            self.log(f"[{self.pair.key}] memory seed {base + k}: {'success' if r.success else 'failure'} "
                     f"({done}/{n}, {time.perf_counter() - self.t0:.0f} s)")
        return done

    # ---- the evaluation seeds ---------------------------------------------------------------------
    def finished_seeds(self) -> set[int]:
        if not self.jsonl.exists():
            return set()
        return {json.loads(line)["seed"] for line in self.jsonl.read_text().splitlines() if line.strip()}

    def evaluate_seed(self, seed: int, conditions: Sequence[str] = CONDITIONS) -> dict[str, Any]:
        setup, home = self.setup(seed)
        record: dict[str, Any] = {"pair": self.pair.key, "label": self.pair.label, "seed": seed, "setup": setup,
                                  "weights": self.weights,
                                  "a_source": setup[-1]["source"] if setup else None, "evaluable": home is not None}
        if home is not None:
            record |= run_conditions(self, seed, home, conditions)
        return record

    def run(self, seeds: Sequence[int], conditions: Sequence[str] = CONDITIONS) -> list[dict[str, Any]]:
        done = self.finished_seeds()
        for seed in seeds:
            if seed in done:
                continue
            self.check_weights()
            rec = self.evaluate_seed(seed, conditions)
            self.check_weights()  # a file that changed during this seed: the record is not kept
            with self.jsonl.open("a") as fh:
                fh.write(json.dumps(rec, default=float) + "\n")
            outcome = {c: v["success"] for c, v in rec.get("conditions", {}).items()}
            self.log(f"[{self.pair.key}] seed {seed} (A by {rec['a_source']}): {outcome} "
                     f"({time.perf_counter() - self.t0:.0f} s)")
        return [json.loads(line) for line in self.jsonl.read_text().splitlines() if line.strip()]


def run_pair(pair: HandoffPair, seeds: Sequence[int], out_dir: Path, *, memory_seeds: int = 6,
             memory_seed_base: int = MEASURE_SEED0, conditions: Sequence[str] = CONDITIONS,
             load_policy: Loader = default_loader, log: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """Measure one pair (resumable); returns every finished seed's record for this pair."""
    runner = PairRunner(pair, out_dir, load_policy=load_policy, log=log)
    try:
        banked = runner.build_memory(memory_seeds, memory_seed_base)
        log(f"[{pair.key}] memory bank: {banked} successful rollouts of {pair.second_policy}")
        return runner.run(seeds, conditions)
    finally:
        runner.close()


def main(argv: Sequence[str] | None = None) -> int:
    import argparse


    ap = argparse.ArgumentParser(prog="python -m lab.handoff.run", description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", default=",".join(DEFAULT_ORDER), help=f"comma-separated, of {', '.join(ALL_PAIRS)}")
    ap.add_argument("--seeds", type=int, default=20, help="evaluation seeds 0..N-1")
    ap.add_argument("--memory-seeds", type=int, default=6, help="B's successful rollouts in its memory bank")
    ap.add_argument("--out", type=Path, default=None, help="run folder (default $ROBOHARNESS_HOME/handoff)")
    ap.add_argument("--report-only", action="store_true", help="summarise the JSONL files, run nothing")
    ap.add_argument("--write", action="store_true", help="also write bench-results/bridge_handoff.json")
    args = ap.parse_args(argv)
    out = args.out or data_home() / "handoff"
    pairs = [get_pair(k.strip()) for k in args.pairs.split(",") if k.strip()]
    records: list[dict[str, Any]] = []
    for pair in pairs:
        if args.report_only:
            fp = weights_fingerprint([s.policy for s in pair.setup] + [pair.second_policy])
            path = out / f"{pair.key}.{fp}.jsonl"
            records += [json.loads(x) for x in path.read_text().splitlines() if x.strip()] if path.exists() else []
        else:
            records += run_pair(pair, range(args.seeds), out, memory_seeds=args.memory_seeds)
    report = report_from_records(pairs, records)
    if args.write:

        print("figures:", write_report(report, quick=False))
    print(report.table())
    for note in report.notes:
        print("-", note)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
