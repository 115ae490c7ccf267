"""`roboharness eval`: suites × ablations × seeds through the scripted agent, resumable and parallel.

Episodes follow each benchmark's own protocol on one split (core.split; ``--split test`` by default):
a LIBERO suite's episode k starts from LIBERO's fixed initial state k of the split (test: 25, 26, …;
dev: 0, 1, …), its seed being that state's index; a sampled suite (roboharness_lh, a user suite) runs
the split's seeds (test: 1000, 1001, …; dev: 0, 1, …). ``--seed`` skips that many starts of the split.
``--suite libero`` is LIBERO's four standard suites (spatial, object, goal, 10), the set published
LIBERO figures average over.

Every episode runs through its own MCP client session (in-process server per worker process), on the
executor chosen (lab/executor.py): this process, a local process pool (``--workers N``), or Ray tasks
(``--executor ray [--address auto|ray://HOST:PORT]``). Results are appended to ``results.jsonl`` as
they finish, so an interrupted run resumes where it stopped; an episode whose worker died twice is
recorded as lost (``"lost": true``), left out of the tables and run again on resume.
``summary.json``, ``tables.md`` and PNG plots are written from all results at the end.

Each ablation learns in a private copy of the data home; with ``ROBOHARNESS_MEMORY_URL`` set, also in
a private copy of that PostgreSQL bank (a schema of the same database, named for the run and ablation).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agent.scripted import AgentConfig
from core.paths import data_home
from core.split import Split, libero_states, sampled_seeds, validate_split
from lab.eval.report import summarize, write_outputs
from lab.executor import Outcome, Resources, make_executor
from lab.report import markdown_table
from memory_store.copy import copy_bank
from memory_store.postgres import split_url, with_schema
from sim.suites import LIBERO_SUITES, STANDARD_SUITES, list_tasks

LIBERO_ALIAS = "libero"  # --suite libero: the four standard suites
FILM_EVERY = 4  # an evaluation's films: a frame every 4 control steps (the demo's: every 2)
PERTURBATION_BASE_SUITE = "libero_goal"
PERTURBATION_SEVERITY = 0.6
CATEGORIES = ("robot_init", "language", "layout", "background", "lighting", "camera", "sensor_noise")


@dataclass(frozen=True)
class Job:
    suite: str
    task: str
    seed: int
    ablation: str
    perturbation: tuple[str, float] | None = None
    home: str | None = None  # the ablation's own data home (memory, parameters, cards); not part of the key
    episodes_dir: str | None = None  # where each episode's trace and report go (None: not kept); not in the key
    memory: str | None = None  # the ablation's own PostgreSQL bank (None: the home's SQLite file); not in the key

    @property
    def init_state(self) -> int | None:
        """A LIBERO task's episode starts from the fixed initial state its seed names; others sample by seed."""
        return self.seed if self.suite in LIBERO_SUITES else None

    @property
    def key(self) -> str:
        p = f"{self.perturbation[0]}@{self.perturbation[1]}" if self.perturbation else "nominal"
        return f"{self.ablation}|{self.suite}|{self.task}|{self.seed}|{p}"

    def episode_dir(self) -> Path | None:
        """<episodes_dir>/<ablation>/<task>/seed<k>[_<category>]: trace.json (replayable), report.json/.md."""
        if self.episodes_dir is None:
            return None
        tail = f"_{self.perturbation[0]}" if self.perturbation else ""
        return Path(self.episodes_dir) / self.ablation.replace(":", "_") / self.task / f"seed{self.seed}{tail}"


def suites_of(suite: str) -> tuple[str, ...]:
    """The suites ``--suite`` names: the four standard LIBERO suites for ``libero``, else that one."""
    return STANDARD_SUITES if suite == LIBERO_ALIAS else (suite,)


def episode_seeds(suite: str, episodes: int, split: Split, skip: int = 0) -> list[int]:
    """The seeds of a suite's episodes on ``split``: LIBERO initial-state indices, or sampled-layout seeds."""
    if suite in LIBERO_SUITES:
        return libero_states(split, episodes, skip)
    return sampled_seeds(split, episodes, skip)


def make_jobs(suite: str, episodes: int, ablations: list[str], seed: int,
              tasks_filter: list[str] | None = None, categories: list[str] | None = None,
              split: str = "test") -> list[Job]:
    """Every episode to run. ``seed`` skips that many starts of ``split`` (so ``--seed 2 --episodes 3``
    on test runs LIBERO initial states 27-29, or lh seeds 1002-1004)."""
    split = validate_split(split)
    if seed < 0:
        raise SystemExit(f"--seed counts the starts of the split to skip: it must be >= 0, got {seed}")

    names = (PERTURBATION_BASE_SUITE,) if suite == "perturbation" else suites_of(suite)
    unknown = sorted(set(tasks_filter or ()) - {t.name for n in names for t in list_tasks(n)})
    if unknown:
        raise SystemExit(f"unknown task(s) for suite {suite}: {', '.join(unknown)}; "
                         f"`roboharness tasks --suite {names[0]}` lists them")

    def chosen(suite_name: str) -> list[Any]:
        tasks = list_tasks(suite_name)
        return [t for t in tasks if t.name in tasks_filter] if tasks_filter else tasks

    jobs: list[Job] = []
    if suite == "perturbation":
        tasks = chosen(PERTURBATION_BASE_SUITE)
        unknown_cats = sorted(set(categories or ()) - set(CATEGORIES))
        if unknown_cats:
            raise SystemExit(f"unknown perturbation categor{'y' if len(unknown_cats) == 1 else 'ies'} "
                             f"{', '.join(unknown_cats)}: {', '.join(CATEGORIES)}")
        seeds = episode_seeds(PERTURBATION_BASE_SUITE, episodes, split, seed)
        for ablation in ablations:
            for cat in (c for c in CATEGORIES if not categories or c in categories):
                for k, s in enumerate(seeds):
                    t = tasks[k % len(tasks)]
                    jobs.append(Job(PERTURBATION_BASE_SUITE, t.name, s, ablation, (cat, PERTURBATION_SEVERITY)))
        return jobs
    for ablation in ablations:
        for name in suites_of(suite):
            seeds = episode_seeds(name, episodes, split, seed)
            for t in chosen(name):
                for s in seeds:
                    jobs.append(Job(name, t.name, s, ablation))
    return jobs


def run_job(job: Job) -> dict[str, Any]:
    """One episode in this process (the worker entry point)."""
    from lab.eval.episode import run_episode

    if job.home is not None:  # each server this process builds reads the home when it starts
        os.environ["ROBOHARNESS_HOME"] = job.home
    if job.memory is not None:
        os.environ["ROBOHARNESS_MEMORY_URL"] = job.memory
    perturbation = {"category": job.perturbation[0], "severity": job.perturbation[1]} if job.perturbation else None
    t0 = time.monotonic()
    try:
        films = job.episodes_dir is not None  # an episode kept is filmed too (the report's contact sheet)
        report = run_episode(job.suite, job.task, job.seed, init_state=job.init_state,
                             record_video=films, record_every=FILM_EVERY, config=AgentConfig.ablation(job.ablation),
                             perturbation=perturbation, out_dir=job.episode_dir())
        rec = report.to_dict()
    except Exception as exc:  # one broken episode must not end the evaluation; it is recorded as such
        rec = {"success": False, "progress": 0.0, "error": describe_error(exc), "subtasks": []}
    rec["wall_s"] = round(time.monotonic() - t0, 1)  # what one episode costs, scene building included
    rec.update(_identity(job))
    return rec


def _identity(job: Job) -> dict[str, Any]:
    return {"key": job.key, "ablation": job.ablation, "suite": job.suite, "task": job.task, "seed": job.seed,
            "perturbation": job.perturbation[0] if job.perturbation else None}


def record_of(out: Outcome) -> dict[str, Any]:
    """The results.jsonl line of one executor outcome. run_job records an episode's own failures, so an
    outcome with an error is the infrastructure's (a worker that died twice, a task Ray could not place):
    recorded as lost, with why, and run again when the evaluation resumes."""
    if out.error is not None:
        return {**_identity(out.item), "success": False, "progress": 0.0, "subtasks": [], "lost": True,
                "error": out.error, "attempts": out.attempts}
    rec = dict(out.value)
    rec["attempts"] = out.attempts
    if out.first_loss:
        rec["first_loss"] = out.first_loss
    return rec


def describe_error(exc: BaseException) -> str:
    """``Type: message`` of what went wrong, through the task groups the MCP client runs in ("unhandled
    errors in a TaskGroup" says nothing) down to the first exception that is not a group, with the
    place it was raised."""
    import traceback

    while isinstance(exc, BaseExceptionGroup) and exc.exceptions:
        exc = exc.exceptions[0]
    where = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
    at = f" (at {Path(where[0].filename).name}:{where[0].lineno})" if where else ""
    return f"{type(exc).__name__}: {exc}{at}"


def ablation_home(out: Path, ablation: str) -> Path:
    """The ablation's private data home under ``out``: a copy of the current one, made once.

    Rollouts are stored, statistics and cards revised, parameters evolved as episodes run; with one
    shared home the ablations would learn from each other (and change the user's own memory). Each
    starts from the same copy of the current home and keeps it when the run resumes.
    """
    import shutil


    home = out / "homes" / ablation.replace(":", "_")
    if not home.exists():
        tmp = home.with_name(home.name + ".partial")
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.copytree(data_home(), tmp, ignore=shutil.ignore_patterns("resources", "recordings", "*.partial"))
        tmp.rename(home)
    return home


def ablation_bank(out: Path, ablation: str) -> str | None:
    """With $ROBOHARNESS_MEMORY_URL set, the ablation's own bank: a copy of that one, made once, in a
    schema of the same database named for this run (its --out) and the ablation."""
    url = os.environ.get("ROBOHARNESS_MEMORY_URL")
    if not url:
        return None
    run = hashlib.sha1(str(out.resolve()).encode()).hexdigest()[:8]
    name = f"{split_url(url)[1]}_{ablation.replace(':', '_').lower()}_{run}"[-63:].lstrip("0123456789")
    bank = with_schema(url, name)
    copy_bank(url, bank)
    return bank


def read_results(path: Path) -> dict[str, dict[str, Any]]:
    """The episodes results.jsonl holds, by key (the last line of a key wins). A lost episode says
    nothing about the agent: it is left out, so a resumed run plays it again."""
    done: dict[str, dict[str, Any]] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                rec = json.loads(line)
                if not rec.get("lost"):
                    done[rec["key"]] = rec
    return done


def main(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ablations = args.ablation or ["full"]
    if getattr(args, "category", None) and args.suite != "perturbation":
        raise SystemExit("--category selects categories of the perturbation suite: use --suite perturbation")
    jobs = make_jobs(args.suite, args.episodes, ablations, args.seed, getattr(args, "task", None),
                     getattr(args, "category", None), getattr(args, "split", "test"))
    shared = getattr(args, "shared_home", False)
    homes = {a: None if shared else str(ablation_home(out, a)) for a in ablations}
    banks = {a: None if shared else ablation_bank(out, a) for a in ablations}
    episodes_dir = None if getattr(args, "no_traces", False) else str(out / "episodes")
    jobs = [Job(j.suite, j.task, j.seed, j.ablation, j.perturbation, homes[j.ablation], episodes_dir,
                banks[j.ablation]) for j in jobs]
    results_path = out / "results.jsonl"
    done = read_results(results_path)
    todo = [j for j in jobs if j.key not in done]
    executor = make_executor(getattr(args, "executor", "pool"), workers=args.workers,
                             address=getattr(args, "address", None),
                             resources=Resources(getattr(args, "episode_cpus", 1.0),
                                                 getattr(args, "episode_memory_gb", 3.0)))
    print(f"{len(jobs)} episodes ({len(done)} already done, {len(todo)} to run) on the {executor.kind} executor "
          f"with {executor.workers} worker(s)")
    if getattr(args, "address", None) and not os.environ.get("ROBOHARNESS_MEMORY_URL"):
        print("note: the memory is a SQLite file under --out, safe on one machine only; on a cluster of several "
              "set ROBOHARNESS_MEMORY_URL=postgresql://... (README, 'Running on a cluster')")
    lost: list[dict[str, Any]] = []
    with results_path.open("a") as sink, tqdm(total=len(todo), unit="episode") as bar, executor:
        for outcome in executor.map(run_job, todo):
            rec = record_of(outcome)
            sink.write(json.dumps(rec, default=str) + "\n")
            sink.flush()
            bar.update(1)
            if rec.get("lost"):
                lost.append(rec)
            else:
                done[rec["key"]] = rec
            bar.set_postfix(success=f"{sum(1 for r in done.values() if r.get('success'))}/{len(done)}")
    for rec in lost:
        print(f"lost (not counted; rerun the command to run it again): {rec['key']}: {rec['error']}")
    summary = summarize([done[j.key] for j in jobs if j.key in done])
    write_outputs(out, summary)
    print(markdown_table(summary["overall"]))
    print(f"\nfull tables: {out / 'tables.md'}")
    return 0
