"""The capability matrix: every shipped policy x skill type x start condition x perturbation.

    roboharness bench capability [--quick]        the whole matrix (resumable), JSON + Markdown table
    python -m lab.capability.matrix --perturbation nominal --perturbation camera --seeds 10 ...   a slice

This is the ground truth routing must exploit (issue 4): where each policy succeeds, refuses or fails.
Every cell is measured in a real LIBERO session of the libero_goal scene (one env serves every cell:
all libero_goal tasks share the scene; ``lab.bench.policies.scene_rows`` opens it), through the policy
runner (safety filter, success = the subtask's BDDL predicate checked by the simulator).

Axes
* policy: whatever ``policies.registry`` offers now (the command uses the shipped weights and code).
* skill type: pick-and-place of a known object (the bowl), of an unknown one (the wine bottle: in no
  TAMP object set and no BC dataset), and each articulated skill the scene has (open / close a
  drawer, turn the stove on / off). ``close`` and ``turn_off`` start from a drawer opened / a stove
  turned on by the privileged expert — scene set-up only, never counted. The microwave skills are not
  in this scene and no policy or expert here solves its door, so they have no cell.
* start: ``default`` (LIBERO's initial robot configuration) or ``after:<Q>``, the terminal state of
  another policy Q that first ran the subtask an lh episode would put before this one (an
  articulated subtask before a pick-and-place, a pick-and-place before an articulated one). Seeds
  where Q did not move the robot at all (it refused or was unavailable) are the default start again
  and are not counted in that cell (``prior_no_motion``).
* perturbation: nominal and the seven LIBERO-Plus categories of ``sim.perturbations`` at
  ``SEVERITY``; ``language`` paraphrases the instruction the policy is given.
* seeds: the dev-split starts ``lab.dev_starts`` keeps for measurements (LIBERO initial states 24..20,
  held out from the demonstrations, which start from 0-19), episode seed ``SEED0 + i``.

Resumable: each finished cell is one line of ``bench-results/capability[.quick].cells.jsonl``, keyed
by the cell, its seeds, its step budget and a fingerprint of the policy's code and weights; a rerun
skips cells it already has (a retrained policy's cells are measured again).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import PolicyUnavailable
from core.paths import POLICY_CARDS_DIR, PROJECT_ROOT, WEIGHTS_DIR
from core.split import LIBERO_INIT_STATES
from core.stats import wilson
from lab.bench.policies import scene_rows
from lab.capability.plan import (
    CELLS,
    NOMINAL,
    PERTURBATIONS,
    SEED0,
    SEVERITY,
    Cell,
    Plan,
    quick_plan,
)
from lab.capability.report import report
from lab.dev_starts import measure_start
from lab.expert.expert import PrivilegedExpert
from lab.report import BenchReport, write_report
from policies.port import Policy
from policies.registry import POLICIES, list_policies, load_policy
from policies.runner import run_policy
from sim.paraphrase import paraphrase
from sim.subtasks import Subtask
from sim.types import Perturbation

ROOT = PROJECT_ROOT


def fingerprint(policy: str) -> str:
    """A hash of what decides a policy's behaviour here: its package's code, data and weights, and its
    card (a remote policy's endpoint). A retrained or edited policy gets new cells."""

    target = POLICIES.get(policy)
    if target is None:  # registered at run time (a callable): its name is all there is to go by
        return hashlib.sha1(f"runtime:{policy}".encode()).hexdigest()[:12]
    module = target.split(":", 1)[0]
    parts = module.split(".")
    base = ROOT.joinpath(*parts[:2]) if len(parts) > 2 else ROOT.joinpath(*parts)
    files: list[Path] = sorted(base.rglob("*.py")) + sorted(base.rglob("*.yaml")) if base.is_dir() else \
        [base.with_suffix(".py")]
    files += [p for p in (WEIGHTS_DIR / f"{policy}.pt", POLICY_CARDS_DIR / f"{policy}.md") if p.exists()]
    h = hashlib.sha1(target.encode())
    for p in files:
        if p.is_file():
            h.update(p.name.encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:12]


def cell_key(policy: str, cell: Cell, start: str, perturbation: str, seeds: int, severity: float,
             fp: str) -> str:
    return "|".join([policy, cell.case, start, perturbation if perturbation == NOMINAL else
                     f"{perturbation}@{severity:g}", f"seeds={seeds}@{SEED0}:dev", f"budget={cell.max_steps}", fp])


@dataclass
class Done:
    """The JSONL of finished cells: read at start, appended to after every cell."""

    path: Path
    rows: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.path.exists():
            for line in self.path.read_text(encoding="utf-8").splitlines():
                if line.strip():
                    try:
                        row = json.loads(line)
                    except json.JSONDecodeError:  # a line cut short by a kill: that cell runs again
                        continue
                    self.rows[row["key"]] = row

    def add(self, row: dict[str, Any]) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("ab") as f:
            cut = f.tell() > 0 and self.path.read_bytes()[-1:] != b"\n"  # a line cut short by a kill
            f.write((("\n" if cut else "") + json.dumps(row) + "\n").encode("utf-8"))
        self.rows[row["key"]] = row


class Policies:
    """One instance per policy for the whole run (BC policies load torch weights and a text encoder)."""

    def __init__(self) -> None:
        self._cache: dict[str, Policy] = {}

    def get(self, name: str) -> Policy:
        if name not in self._cache:
            self._cache[name] = load_policy(name)
        return self._cache[name]

    def close(self) -> None:
        for p in self._cache.values():
            p.close()


def _told(subtask: Subtask, perturbation: str, severity: float, seed: int) -> Subtask:
    """The subtask as the policy is told it: paraphrased under the language perturbation."""
    if perturbation != "language" or not subtask.instruction:
        return subtask

    return Subtask(subtask.skill, subtask.obj, subtask.target, paraphrase(subtask.instruction, severity, seed))


def _unreachable(policy: Policy) -> str | None:
    """Why a remote policy's server cannot be reached now (None: reachable, or a local policy)."""
    try:
        policy.connect()
    except PolicyUnavailable as exc:
        return exc.message
    return None


def measure_cell(session: Any, library: Policies, policy: str, cell: Cell, start: str, perturbation: str,
                 seeds: int, severity: float) -> dict[str, Any]:
    """Run one cell's episodes in ``session`` (its perturbation already set) and return its row."""

    t0 = time.monotonic()
    ok = trials = refused = unavailable = no_motion = prep_failed = held = 0
    steps: list[int] = []
    reasons: dict[str, int] = {}
    prior_ok = 0
    episodes: list[dict[str, Any]] = []
    # one probe per cell (not per seed) of a remote policy's server, and of a remote prior's
    down = _unreachable(library.get(policy))
    prior_down = _unreachable(library.get(start.split(":", 1)[1])) if start != "default" and not down else None
    for i in range(seeds):
        first = measure_start(i, LIBERO_INIT_STATES, SEED0)  # the matrix runs in libero_goal
        seed, init = first["seed"], first["init_state"]
        if down:
            trials += 1  # counted as the runner would count it, without spending a set-up or Q's rollout first
            unavailable += 1
            reasons["unavailable"] = reasons.get("unavailable", 0) + 1
            episodes.append({"seed": seed, "init_state": init, "success": False, "steps": 0,
                             "reason": "unavailable", "message": down})
            continue
        if prior_down:
            no_motion += 1  # the prior cannot move the robot: no set-up spent on it
            episodes.append(
                {"seed": seed, "init_state": init, "outcome": "prior_no_motion", "prior_reason": "unavailable"}
            )
            continue
        session.reset(seed=seed, init_state=init)
        prepared = True
        for prep in cell.prepare:  # scene set-up by the privileged expert, not part of the measurement
            r = run_policy(session, PrivilegedExpert(session), prep, cell.max_steps, record=False,
                           stop_on_success=False)
            prepared = prepared and r.success
        if not prepared:
            prep_failed += 1
            episodes.append({"seed": seed, "init_state": init, "outcome": "preparation_failed"})
            continue
        if start != "default":
            q = start.split(":", 1)[1]
            r0 = run_policy(session, library.get(q), _told(cell.prior, perturbation, severity, seed),
                            cell.max_steps, record=False, finish_steps=60)
            prior_ok += r0.success
            if r0.steps == 0:
                no_motion += 1
                episodes.append({"seed": seed, "init_state": init, "outcome": "prior_no_motion",
                                 "prior_reason": r0.failure_reason})
                continue
        if session.evaluate([cell.subtask.predicate])[0].satisfied:
            held += 1  # the prior (or the set-up) already did it: the runner would not ask the policy
            episodes.append({"seed": seed, "init_state": init, "outcome": "goal_already_held"})
            continue
        r = run_policy(session, library.get(policy), _told(cell.subtask, perturbation, severity, seed),
                       cell.max_steps, record=False)
        trials += 1
        ok += r.success
        if r.success:
            steps.append(r.steps)
        else:
            reasons[r.failure_reason or "?"] = reasons.get(r.failure_reason or "?", 0) + 1
        refused += int(r.failure_reason == "out_of_competence" and r.steps == 0)
        unavailable += int(r.failure_reason == "unavailable")
        episodes.append({"seed": seed, "init_state": init, "success": bool(r.success), "steps": r.steps,
                         "reason": r.failure_reason, **({} if r.success else {"message": r.message[:400]})})
    lo, hi = wilson(ok, trials)
    return {
        "policy": policy, "skill_type": cell.skill_type, "case": cell.case, "start": start,
        "perturbation": perturbation if perturbation == NOMINAL else f"{perturbation}@{severity:g}",
        "successes": ok, "trials": trials, "success_rate": (ok / trials) if trials else None,
        "ci95_lo": round(lo, 3), "ci95_hi": round(hi, 3),
        "refused_before_acting": refused, "unavailable": unavailable, "prior_no_motion": no_motion,
        "prior_successes": prior_ok, "preparation_failed": prep_failed, "goal_already_held": held,
        "median_steps": float(np.median(steps)) if steps else None,
        "failures": ", ".join(f"{k}:{v}" for k, v in sorted(reasons.items())) or "-",
        "seeds_asked": seeds, "episodes": episodes, "wall_s": round(time.monotonic() - t0, 1),
    }


def matrix_rows(session: Any, _seeds: Iterable[int], plan: Plan, done: Done,
                log: Callable[[str], None] = lambda m: print(m, file=sys.stderr, flush=True)) -> list[dict[str, Any]]:
    """Every cell of ``plan``: from ``done`` where already measured, else measured now and appended."""
    fps = {p: fingerprint(p) for p in plan.policies}
    library = Policies()
    rows: list[dict[str, Any]] = []
    total, n = plan.size(), 0
    try:
        for pert in plan.perturbations:
            session.set_perturbation(None if pert == NOMINAL else Perturbation(pert, plan.severity))
            for cell in plan.cells:
                for policy in plan.policies:
                    for start in plan.starts_for(policy):
                        n += 1
                        key = cell_key(policy, cell, start, pert, plan.seeds, plan.severity, fps[policy])
                        if key in done.rows:
                            rows.append(done.rows[key])
                            continue
                        row = {"key": key, **measure_cell(session, library, policy, cell, start, pert,
                                                          plan.seeds, plan.severity)}
                        done.add(row)
                        rows.append(row)
                        log(f"[capability {n}/{total}] {policy} {cell.case} {start} {row['perturbation']}: "
                            f"{row['successes']}/{row['trials']} ({row['wall_s']:.0f} s)")
    finally:
        session.set_perturbation(None)
        library.close()
    return rows


def _run(plan: Plan, name: str, done_path: Path) -> BenchReport:

    done = Done(done_path)
    before = len(done.rows)
    t0 = time.monotonic()
    rows, _ = scene_rows(matrix_rows, quick=True, plan=plan, done=done)
    return report(rows, plan, len(done.rows) - before, time.monotonic() - t0, name, done_path)


def _report_only(plan: Plan, name: str, done_path: Path, current: bool = False) -> BenchReport:
    """The plan's cells as far as the cells file has them (the latest line per cell, whatever policy
    fingerprint it was measured with): what a stopped run had finished. ``current``: only cells measured
    with each policy's fingerprint now (the others are stale: counted in a note, left out)."""
    done = Done(done_path)
    fps = {p: fingerprint(p) for p in plan.policies} if current else {}
    latest: dict[str, dict[str, Any]] = {}
    for key, row in done.rows.items():
        base, fp = key.rsplit("|", 1)
        if not current or fps.get(row["policy"]) == fp:
            latest[base] = row
    rows = []
    for pert in plan.perturbations:
        for cell in plan.cells:
            for policy in plan.policies:
                for start in plan.starts_for(policy):
                    key = cell_key(policy, cell, start, pert, plan.seeds, plan.severity, "").rsplit("|", 1)[0]
                    if key in latest:
                        rows.append(latest[key])
    rep = report(rows, plan, 0, 0.0, name, done_path)
    if current:
        stale = {k.rsplit("|", 1)[0] for k in done.rows} - set(latest)
        rep.figures["stale_cells_left_out"] = len(stale)
        rep.notes.append(f"current fingerprints only {fps}; {len(stale)} cells in the file measured with "
                         "another fingerprint (or none now) left out")
    return rep


def run(quick: bool = False) -> BenchReport:
    """``roboharness bench capability``: the whole matrix (resumable), or --quick: one seed of two cells."""

    policies = tuple(list_policies())
    if quick:
        return _run(quick_plan(policies), "capability", Path("bench-results/capability.quick.cells.jsonl"))
    return _run(Plan(policies), "capability", Path("bench-results/capability.cells.jsonl"))


def main(argv: list[str] | None = None) -> int:
    """A slice of the matrix (same cells file as the full run, so a slice counts towards it)."""

    ap = argparse.ArgumentParser(description="a slice of the capability matrix")
    ap.add_argument("--policy", action="append", help="default: every registered policy")
    ap.add_argument("--case", action="append", choices=[c.case for c in CELLS])
    ap.add_argument("--start", action="append", help="default, after:<policy>; default: all")
    ap.add_argument("--perturbation", action="append", choices=PERTURBATIONS)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--severity", type=float, default=SEVERITY)
    ap.add_argument("--name", default="capability_slice", help="bench-results/NAME.json")
    ap.add_argument("--report-only", action="store_true",
                    help="no simulation: the report of the plan's cells already in the cells file (any fingerprint)")
    ap.add_argument("--current", action="store_true",
                    help="with --report-only: only cells measured with each policy's current fingerprint")
    args = ap.parse_args(argv)
    policies = tuple(args.policy or list_policies())
    cells = tuple(c for c in CELLS if not args.case or c.case in args.case)
    plan = Plan(policies, cells, tuple(args.start) if args.start else None,
                tuple(args.perturbation or PERTURBATIONS), args.seeds, args.severity)
    done_path = Path("bench-results/capability.cells.jsonl")
    rep = (
        _report_only(plan, args.name, done_path, args.current) if args.report_only else _run(plan, args.name, done_path)
    )
    path = write_report(rep, quick=False)
    print(rep.table())
    print("\n" + "\n".join(f"- {n}" for n in rep.notes))
    print(f"\nfigures: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
