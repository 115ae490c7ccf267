"""`roboharness memory seed|stats|check` (wired in cli/main.py).

    seed   import $ROBOHARNESS_HOME/recordings/*.npz, then run and record the seed rollouts in LIBERO
           (--quick: one task, one initial state), each plan item a task of the executor (--executor
           pool --workers N, or --executor ray [--address ...]). Idempotent: a plan already run is skipped.
    copy   copy the bank (--db, or the default one) into an empty one (--to PATH or postgresql://...)
    stats  counts and the per-policy x task-type statistics with their Beta posteriors
    check  open (refusing foreign or damaged files), verify integrity and bring the faiss index in line
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from lab.report import markdown_table

if TYPE_CHECKING:  # at run time the memory store is imported by _open, when a command needs it
    from memory_store.db import MemoryStore


def _open(args: argparse.Namespace) -> MemoryStore:
    from memory_store import open_default_store

    return open_default_store(args.db)


def memory_main(args: argparse.Namespace) -> int:
    if args.action == "seed":
        return _seed(args)
    if args.action == "stats":
        return _stats(args)
    if args.action == "copy":
        return _copy(args)
    return _check(args)


def _seed(args: argparse.Namespace) -> int:
    from lab.executor import make_executor
    from lab.seed import (
        SEED_PLAN,
        available_seed_policies,
        import_recordings,
        run_seed_rollouts,
    )

    executor = make_executor(getattr(args, "executor", "pool"), workers=getattr(args, "workers", 1),
                             address=getattr(args, "address", None))
    with _open(args) as store, executor:
        imported = import_recordings(store)
        print(f"imported {imported} new recording(s)")
        plan = SEED_PLAN[:1] if args.quick else SEED_PLAN
        inits = (0,) if args.quick else (0, 1, 2)
        policies = available_seed_policies()
        print(f"seed plan: {len(plan)} subtask(s) x {len(inits)} initial state(s), privileged expert + "
              f"{', '.join(policies) or 'no registered local policy'}")
        counts = run_seed_rollouts(store, plan=plan, init_states=inits, policies=policies, executor=executor)
        print(f"stored {counts['stored']} new rollouts ({counts['successes']} successful); "
              f"{counts['already_done']} already in memory, {counts['out_of_competence']} refused by the policy")
        print(store.counts())
    return 0


def _stats(args: argparse.Namespace) -> int:
    with _open(args) as store:
        print(store.counts())
        rows = [{**s.group, "successes": s.successes, "failures": s.failures,
                 "posterior_mean": s.posterior_mean, "ci95": f"[{s.ci95_low:.2f}, {s.ci95_high:.2f}]",
                 "mean_duration_s": s.mean_duration_s if s.mean_duration_s is not None else ""}
                for s in store.statistics(group_by=("policy", "skill", "perturbation"))]
        print(markdown_table(rows) if rows else "(no trajectories yet: run `roboharness memory seed`)")
    return 0


def _check(args: argparse.Namespace) -> int:
    with _open(args) as store:
        report = store.integrity()
        rebuilt = store.text_index.rebuilt
        print(f"{store.location}: schema v{report['schema_version']}, {report['trajectories']} trajectories, "
              f"{report['nodes']} nodes, {report['instructions']} instructions; faiss index "
              f"{'rebuilt' if rebuilt else 'verified'} ({len(store.text_index)} entries)")
        for problem in report["problems"]:
            print(f"  problem: {problem}")
        print("ok" if report["ok"] else "NOT OK")
        return 0 if report["ok"] else 1


def _copy(args: argparse.Namespace) -> int:
    from memory_store import default_location
    from memory_store.copy import copy_bank
    from memory_store.postgres import redact

    if not args.to:
        raise SystemExit("memory copy needs --to PATH or --to postgresql://...")
    source = args.db or default_location()
    n = copy_bank(source, args.to)
    print(f"copied {n} trajectories from {redact(str(source))} to {redact(args.to)}" if n else
          f"{redact(args.to)} already holds this copy: nothing copied")
    return 0
