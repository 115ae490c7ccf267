"""`roboharness eval`: suites × ablations × seeds through the scripted agent, resumable and parallel.

Every episode runs through its own MCP client session (in-process server per worker process).
Results are appended to ``results.jsonl`` as they finish, so an interrupted run resumes where it
stopped; ``summary.json``, ``tables.md`` and PNG plots are written from all results at the end.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from core.bench import markdown_table
from core.stats import mean_ci, wilson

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

    @property
    def key(self) -> str:
        p = f"{self.perturbation[0]}@{self.perturbation[1]}" if self.perturbation else "nominal"
        return f"{self.ablation}|{self.suite}|{self.task}|{self.seed}|{p}"


def make_jobs(suite: str, episodes: int, ablations: list[str], seed: int) -> list[Job]:
    from sim.suites import list_tasks

    jobs: list[Job] = []
    if suite == "perturbation":
        tasks = list_tasks(PERTURBATION_BASE_SUITE)
        for ablation in ablations:
            for cat in CATEGORIES:
                for k in range(episodes):
                    t = tasks[k % len(tasks)]
                    jobs.append(Job(PERTURBATION_BASE_SUITE, t.name, seed + k, ablation, (cat, PERTURBATION_SEVERITY)))
        return jobs
    for ablation in ablations:
        for t in list_tasks(suite):
            for k in range(episodes):
                jobs.append(Job(suite, t.name, seed + k, ablation))
    return jobs


def run_job(job: Job) -> dict[str, Any]:
    """One episode in this process (the worker entry point)."""
    from agent.episode import run_episode
    from agent.scripted import AgentConfig

    perturbation = {"category": job.perturbation[0], "severity": job.perturbation[1]} if job.perturbation else None
    try:
        report = run_episode(job.suite, job.task, job.seed, config=AgentConfig.ablation(job.ablation),
                             perturbation=perturbation)
        rec = report.to_dict()
    except Exception as exc:  # one broken episode must not end the evaluation; it is recorded as such
        rec = {"success": False, "progress": 0.0, "error": f"{type(exc).__name__}: {exc}", "subtasks": []}
    rec.update({"key": job.key, "ablation": job.ablation, "suite": job.suite, "task": job.task, "seed": job.seed,
                "perturbation": job.perturbation[0] if job.perturbation else None})
    return rec


def summarize(results: list[dict[str, Any]]) -> dict[str, Any]:
    by = defaultdict(list)
    for r in results:
        by[(r["ablation"], r.get("perturbation") or r["task"])].append(r)
    rows = []
    for (ablation, group), rs in sorted(by.items()):
        s = sum(1 for r in rs if r.get("success"))
        lo, hi = wilson(s, len(rs))
        pm, plo, phi = mean_ci([float(r.get("progress") or 0.0) for r in rs])
        rows.append({"ablation": ablation, "class": group, "n": len(rs), "success": s / len(rs),
                     "success_ci95": f"[{lo:.2f}, {hi:.2f}]", "progress": pm, "progress_ci95": f"[{plo:.2f}, {phi:.2f}]"})
    overall = []
    for ablation in sorted({r["ablation"] for r in results}):
        rs = [r for r in results if r["ablation"] == ablation]
        s = sum(1 for r in rs if r.get("success"))
        lo, hi = wilson(s, len(rs))
        pm, plo, phi = mean_ci([float(r.get("progress") or 0.0) for r in rs])
        overall.append({"ablation": ablation, "n": len(rs), "success": s / len(rs), "success_ci95": f"[{lo:.2f}, {hi:.2f}]",
                        "progress": pm, "progress_ci95": f"[{plo:.2f}, {phi:.2f}]"})
    usage = defaultdict(lambda: defaultdict(int))
    for r in results:
        group = r.get("perturbation") or "nominal"
        for st in r.get("subtasks", []):
            for a in st.get("attempts", []):
                usage[(r["ablation"], group)][a["policy"]] += 1
    usage_rows = []
    for (ablation, group), counts in sorted(usage.items()):
        total = sum(counts.values())
        usage_rows.append({"ablation": ablation, "context": group,
                           **{p: round(c / total, 3) for p, c in sorted(counts.items())}})
    return {"per_class": rows, "overall": overall, "policy_usage": usage_rows}


def write_outputs(out: Path, summary: dict[str, Any]) -> None:
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    md = ["# Evaluation", "", "## Overall", "", markdown_table(summary["overall"]), "",
          "## Per class", "", markdown_table(summary["per_class"]), ""]
    if summary["policy_usage"]:
        cols = sorted({k for r in summary["policy_usage"] for k in r})
        cols = ["ablation", "context"] + [c for c in cols if c not in ("ablation", "context")]
        md += ["## Policy usage ratios", "", markdown_table(summary["policy_usage"], cols), ""]
    (out / "tables.md").write_text("\n".join(md))
    _plot(out, summary)


def _plot(out: Path, summary: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = summary["per_class"]
    if not rows:
        return
    classes = sorted({r["class"] for r in rows})
    ablations = sorted({r["ablation"] for r in rows})
    fig, ax = plt.subplots(figsize=(max(6, len(classes) * 0.9), 4))
    width = 0.8 / max(1, len(ablations))
    for i, a in enumerate(ablations):
        vals = [next((r["success"] for r in rows if r["class"] == c and r["ablation"] == a), 0.0) for c in classes]
        ax.bar([k + i * width for k in range(len(classes))], vals, width, label=a)
    ax.set_xticks([k + 0.4 - width / 2 for k in range(len(classes))])
    ax.set_xticklabels(classes, rotation=45, ha="right", fontsize=7)
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "success_per_class.png", dpi=120)
    plt.close(fig)


def main(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ablations = args.ablation or ["full"]
    jobs = make_jobs(args.suite, args.episodes, ablations, args.seed)
    results_path = out / "results.jsonl"
    done: dict[str, dict[str, Any]] = {}
    if results_path.exists():
        for line in results_path.read_text().splitlines():
            if line.strip():
                rec = json.loads(line)
                done[rec["key"]] = rec
    todo = [j for j in jobs if j.key not in done]
    print(f"{len(jobs)} episodes ({len(done)} already done, {len(todo)} to run) with {args.workers} worker(s)")
    with results_path.open("a") as sink, tqdm(total=len(todo), unit="episode") as bar:
        def keep(rec: dict[str, Any]) -> None:
            done[rec["key"]] = rec
            sink.write(json.dumps(rec, default=str) + "\n")
            sink.flush()
            bar.update(1)
            bar.set_postfix(success=f"{sum(1 for r in done.values() if r.get('success'))}/{len(done)}")

        if args.workers <= 1:
            for job in todo:
                keep(run_job(job))
        else:
            import multiprocessing as mp

            with ProcessPoolExecutor(max_workers=args.workers, mp_context=mp.get_context("spawn")) as pool:
                futures = [pool.submit(run_job, j) for j in todo]
                for fut in as_completed(futures):
                    keep(fut.result())
    summary = summarize([done[j.key] for j in jobs if j.key in done])
    write_outputs(out, summary)
    print(markdown_table(summary["overall"]))
    print(f"\nfull tables: {out / 'tables.md'}")
    return 0
