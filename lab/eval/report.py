"""The evaluation's figures: tables in the paper's format and PNG plots, from the episode records.

Everything here is pure arithmetic on the records ``roboharness eval`` appended to ``results.jsonl``
(one dict per episode, the agent's :class:`~agent.scripted.EpisodeReport` plus the job's key), so a
summary can be rebuilt at any time from a partial or resumed run:

* first, the shape of the openpi / LeRobot LIBERO tables: success per suite with a Wilson 95%
  interval and the average over suites, published figures beside ours only as labelled published
  ones (lab/eval/published.py), each row naming the split its episodes came from;
* success and progress per task and overall, with 95% intervals (Wilson; normal for progress);
* what each ablation costs against the full system, paired on (task, seed, perturbation), with the
  exact McNemar test on the discordant pairs;
* policy usage ratios per context (nominal or perturbation category);
* the paper's Fig. 3: each policy's invocation ratio inside the full system against its standalone
  success (the ``only:<policy>`` ablation) in the same context;
* per perturbation category, the full system against the best single policy;
* a contact sheet of the failed episodes (first and last frame of each one's film, lab/eval/films.py).
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from core.split import start_split
from core.stats import mean_ci, wilson
from lab.eval.films import contact_sheet
from lab.eval.published import PUBLISHED
from lab.report import markdown_table
from sim.suites import LIBERO_SUITES, STANDARD_SUITES
from tools.evolution.validation import mcnemar_exact

FULL = "full"


def _context(r: dict[str, Any]) -> str:
    return r.get("perturbation") or "nominal"


def split_of(r: dict[str, Any]) -> str:
    """The split an episode's start belongs to: a LIBERO episode's seed is its fixed initial state."""
    seed = int(r.get("seed", 0))
    return start_split(seed, seed if r.get("suite") in LIBERO_SUITES else None)


def held_some_step(r: dict[str, Any]) -> bool:
    """LIBERO's own criterion: the whole goal held after some step (its protocol ends the episode there).
    ``success`` is stricter: it asks the goal to hold at the end, after the agent has let go."""
    return bool(r.get("success")) or r.get("goal_first_held_at") is not None


def _recorded_held(rs: list[dict[str, Any]]) -> bool:
    """Whether these episodes are LIBERO's and record its criterion (runs before it was recorded do not;
    a staged task latches its stages instead)."""
    scored = [r for r in rs if not r.get("error")]  # an episode that ended in an error scores neither way
    return bool(scored) and all("goal_first_held_at" in r and r.get("suite") in LIBERO_SUITES for r in scored)


def _percent(s: int, n: int) -> str:
    lo, hi = wilson(s, n)
    return f"{100 * s / n:.1f} [{100 * lo:.1f}, {100 * hi:.1f}]" if n else "-"


def benchmark_table(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per suite (then the average over them): episodes, the split, each ablation's success %
    with its Wilson 95% interval, and the published figures for that suite where a source gives one."""
    present = {r.get("suite", "") for r in results}
    suites = [x for x in STANDARD_SUITES if x in present] + sorted(present - set(STANDARD_SUITES))
    ablations = sorted({r["ablation"] for r in results}, key=lambda a: (a != FULL, a))
    rows = []
    for suite in suites:
        rs = [r for r in results if r.get("suite") == suite]
        row: dict[str, Any] = {"suite": suite, "split": "+".join(sorted({split_of(r) for r in rs})),
                               "episodes per ablation": len([r for r in rs if r["ablation"] == ablations[0]])}
        for a in ablations:
            ra = [r for r in rs if r["ablation"] == a]
            row[f"{a}: success % [95% CI]"] = _percent(sum(1 for r in ra if r.get("success")), len(ra))
            if _recorded_held(ra):
                row[f"{a}: goal held at some step (LIBERO's criterion) %"] = _percent(
                    sum(1 for r in ra if held_some_step(r)), len(ra))
        for pub in PUBLISHED:
            row[pub.column()] = pub.per_suite.get(suite, "-")
        rows.append(row)
    if len(suites) > 1:
        avg: dict[str, Any] = {"suite": "average", "split": "+".join(sorted({split_of(r) for r in results})),
                               "episodes per ablation": sum(int(r["episodes per ablation"]) for r in rows)}
        for a in ablations:
            ra = [r for r in results if r["ablation"] == a]
            avg[f"{a}: success % [95% CI]"] = _percent(sum(1 for r in ra if r.get("success")), len(ra))
            if _recorded_held(ra):
                avg[f"{a}: goal held at some step (LIBERO's criterion) %"] = _percent(
                    sum(1 for r in ra if held_some_step(r)), len(ra))
        standard = set(suites) == set(STANDARD_SUITES)
        for pub in PUBLISHED:  # a published average is over the four standard suites only
            avg[pub.column()] = pub.average if standard and pub.average is not None else "-"
        rows.append(avg)
    return rows


def _pair_key(r: dict[str, Any]) -> tuple[str, str, int, str]:
    return (r.get("suite", ""), r["task"], int(r.get("seed", 0)), _context(r))


def _rate_row(rs: list[dict[str, Any]]) -> dict[str, Any]:
    s = sum(1 for r in rs if r.get("success"))
    lo, hi = wilson(s, len(rs))
    pm, plo, phi = mean_ci([float(r.get("progress") or 0.0) for r in rs])
    walls = sorted(float(r["wall_s"]) for r in rs if r.get("wall_s") is not None)
    held = {"held_some_step": round(sum(1 for r in rs if held_some_step(r)) / len(rs), 3)} if _recorded_held(rs) else {}
    return {"n": len(rs), "success": round(s / len(rs), 3), "success_ci95": f"[{lo:.2f}, {hi:.2f}]",
            "progress": round(pm, 3), "progress_ci95": f"[{plo:.2f}, {phi:.2f}]", **held,
            "median_s_per_episode": walls[len(walls) // 2] if walls else "-"}


def _attempts(r: dict[str, Any]) -> list[dict[str, Any]]:
    return [a for st in r.get("subtasks", []) for a in st.get("attempts", [])]


def _subtask_success(rs: list[dict[str, Any]]) -> tuple[int, int]:
    """(subtasks done, subtasks tried) over episodes: a finer view of a policy's standalone competence."""
    done = sum(1 for r in rs for st in r.get("subtasks", []) if st.get("success"))
    tried = sum(len(r.get("subtasks", [])) for r in rs)
    return done, tried


def ablation_costs(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each ablation against the full system on the episodes both ran (same task, seed, context)."""

    full = {_pair_key(r): r for r in results if r["ablation"] == FULL}
    rows = []
    for ablation in sorted({r["ablation"] for r in results} - {FULL}):
        pairs = [(full[_pair_key(r)], r) for r in results if r["ablation"] == ablation and _pair_key(r) in full]
        if not pairs:
            continue
        n = len(pairs)
        fs = sum(1 for f, _ in pairs if f.get("success"))
        as_ = sum(1 for _, a in pairs if a.get("success"))
        only_full = sum(1 for f, a in pairs if f.get("success") and not a.get("success"))
        only_abl = sum(1 for f, a in pairs if a.get("success") and not f.get("success"))
        dprog = sum(float(f.get("progress") or 0) - float(a.get("progress") or 0) for f, a in pairs) / n
        rows.append({"ablation": ablation, "paired_episodes": n, "full_success": round(fs / n, 3),
                     "ablation_success": round(as_ / n, 3), "success_cost_points": round(100 * (fs - as_) / n, 1),
                     "progress_cost_points": round(100 * dprog, 1), "only_full_succeeded": only_full,
                     "only_ablation_succeeded": only_abl,
                     "mcnemar_p": round(mcnemar_exact(only_full, only_abl), 4)})
    return rows


def invocation_vs_standalone(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The paper's Fig. 3: how often the full system calls a policy where that policy alone is good."""
    single = sorted({r["ablation"].split(":", 1)[1] for r in results if r["ablation"].startswith("only:")})
    rows = []
    for policy in single:
        for ctx in sorted({_context(r) for r in results}):
            full = [r for r in results if r["ablation"] == FULL and _context(r) == ctx]
            alone = [r for r in results if r["ablation"] == f"only:{policy}" and _context(r) == ctx]
            if not full or not alone:
                continue
            calls = [a for r in full for a in _attempts(r)]
            done, tried = _subtask_success(alone)
            rows.append({"policy": policy, "context": ctx,
                         "invocation_ratio_full": round(sum(1 for a in calls if a.get("policy") == policy)
                                                        / max(1, len(calls)), 3),
                         "standalone_episode_success": round(sum(1 for r in alone if r.get("success")) / len(alone), 3),
                         "standalone_subtask_success": round(done / tried, 3) if tried else 0.0,
                         "episodes_full": len(full), "episodes_alone": len(alone)})
    return rows


def full_vs_best_single(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per context: is the full system at least as good as the best single policy (the issue's target)?"""
    rows = []
    for ctx in sorted({_context(r) for r in results}):
        full = [r for r in results if r["ablation"] == FULL and _context(r) == ctx]
        singles = defaultdict(list)
        for r in results:
            if r["ablation"].startswith("only:") and _context(r) == ctx:
                singles[r["ablation"]].append(r)
        if not full or not singles:
            continue
        rate = {a: sum(1 for r in rs if r.get("success")) / len(rs) for a, rs in singles.items()}
        prog = {a: sum(float(r.get("progress") or 0) for r in rs) / len(rs) for a, rs in singles.items()}
        best = max(rate, key=lambda a: (rate[a], prog[a]))
        f_rate = sum(1 for r in full if r.get("success")) / len(full)
        f_prog = sum(float(r.get("progress") or 0) for r in full) / len(full)
        rows.append({"context": ctx, "full_success": round(f_rate, 3), "full_progress": round(f_prog, 3),
                     "best_single": best, "best_single_success": round(rate[best], 3),
                     "best_single_progress": round(prog[best], 3),
                     "full_at_least_as_good": f_rate > rate[best] or (f_rate == rate[best] and f_prog >= prog[best])})
    return rows


def summarize(results: list[dict[str, Any]]) -> dict[str, Any]:
    by = defaultdict(list)
    for r in results:
        by[(r["ablation"], r.get("suite", ""), r.get("perturbation") or r["task"])].append(r)
    rows = [{"ablation": a, "suite": suite, "class": g, "split": "+".join(sorted({split_of(r) for r in rs})),
             **_rate_row(rs)} for (a, suite, g), rs in sorted(by.items())]
    overall = [{"ablation": a, **_rate_row([r for r in results if r["ablation"] == a])}
               for a in sorted({r["ablation"] for r in results})]
    usage: dict[tuple[str, str], dict[str, int]] = defaultdict(lambda: defaultdict(int))
    for r in results:
        for a in _attempts(r):
            usage[(r["ablation"], _context(r))][a["policy"]] += 1
    usage_rows = []
    for (ablation, group), counts in sorted(usage.items()):
        total = sum(counts.values())
        usage_rows.append({"ablation": ablation, "context": group,
                           **{p: round(c / total, 3) for p, c in sorted(counts.items())}})
    errors = [{"key": r.get("key"), "error": r["error"]} for r in results if r.get("error")]
    return {"benchmark": benchmark_table(results) if results else [],
            "failures": unmet_goals(results), "per_class": rows, "overall": overall, "policy_usage": usage_rows,
            "ablation_costs": ablation_costs(results), "invocation_vs_standalone": invocation_vs_standalone(results),
            "full_vs_best_single": full_vs_best_single(results), "errors": errors}


def unmet_goals(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each failed episode with the goal predicates that did not hold at its end (recorded by the
    evaluation harness, not seen by the agent), so a failure analysis starts from what broke."""
    rows = []
    for r in results:
        if r.get("success") or r.get("error"):
            continue
        unmet = [p["predicate"] for p in r.get("final_predicates") or [] if not p.get("satisfied")]
        rows.append({"ablation": r["ablation"], "key": r.get("key"),
                     "progress": round(float(r.get("progress") or 0), 3),
                     "not holding at the end": "; ".join(unmet) or "(not recorded)",
                     "report": (r.get("artifacts") or {}).get("report") or "-",
                     "film": (r.get("artifacts") or {}).get("video") or "-"})
    return rows


def _label(key: str) -> str:
    """'full|libero_goal|put_the_bowl_on_the_plate|27|nominal' -> 'full put_the_bowl_on_the… #27'."""
    ablation, _, task, seed, *_ = (key.split("|") + ["", "", "", ""])[:5]
    return f"{ablation} {task if len(task) <= 24 else task[:23] + '…'} #{seed}"


def write_outputs(out: Path, summary: dict[str, Any]) -> None:
    films = [(_label(f["key"]), f["film"]) for f in summary.get("failures", []) if f.get("film", "-") != "-"]
    sheet = contact_sheet(films, out / "failed_episodes.png") if films else None
    if sheet is not None:
        summary["contact_sheet"] = sheet.name
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    md = ["# Evaluation", "", "Success from the simulator's goal predicates; 95% intervals (Wilson for success). "
          "Splits (core.split): LIBERO episodes start from its fixed initial states (test 25-49, dev 0-24), "
          "sampled suites from seeds (test 1000 and up, dev 0-999); nothing learned or tuned here used test.", ""]
    if summary.get("benchmark"):
        md += ["## Success per suite", "",
               "Published figures are the authors' own, on all 50 initial states per task with their models "
               "(sources: " + "; ".join(f"{p.model}: {p.source}" for p in PUBLISHED) + "); none was run here.", "",
               markdown_table(summary["benchmark"]), ""]
    if summary.get("contact_sheet"):
        md += ["## Failed episodes at a glance (first and last frame of each)", "",
               f"![contact sheet]({summary['contact_sheet']})", ""]
    md += ["## Overall", "", markdown_table(summary["overall"]), "",
           "## Per task", "", markdown_table(summary["per_class"]), ""]
    if summary.get("ablation_costs"):
        md += ["## What each ablation costs (paired with the full system; exact McNemar)", "",
               markdown_table(summary["ablation_costs"]), ""]
    if summary["policy_usage"]:
        cols = sorted({k for r in summary["policy_usage"] for k in r})
        cols = ["ablation", "context"] + [c for c in cols if c not in ("ablation", "context")]
        md += ["## Policy usage ratios", "", markdown_table(summary["policy_usage"], cols), ""]
    if summary.get("invocation_vs_standalone"):
        md += ["## Invocation ratio in the full system vs standalone success (the paper's Fig. 3)", "",
               markdown_table(summary["invocation_vs_standalone"]), ""]
    if summary.get("full_vs_best_single"):
        md += ["## Full system vs the best single policy, per context", "",
               markdown_table(summary["full_vs_best_single"]), ""]
    if summary.get("failures"):
        md += [f"## Failed episodes: the goal predicates not holding at the end ({len(summary['failures'])})", "",
               markdown_table(summary["failures"]), ""]
    if summary.get("errors"):
        md += [f"## Episodes that ended in an error ({len(summary['errors'])})", "",
               markdown_table(summary["errors"]), ""]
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
    fig3 = summary.get("invocation_vs_standalone") or []
    if fig3:
        fig, ax = plt.subplots(figsize=(5, 4))
        for policy in sorted({r["policy"] for r in fig3}):
            pts = [r for r in fig3 if r["policy"] == policy]
            ax.scatter([r["standalone_subtask_success"] for r in pts], [r["invocation_ratio_full"] for r in pts],
                       label=policy)
            for r in pts:
                ax.annotate(r["context"], (r["standalone_subtask_success"], r["invocation_ratio_full"]), fontsize=6)
        ax.set_xlabel("standalone subtask success")
        ax.set_ylabel("invocation ratio in the full system")
        ax.set_xlim(-0.05, 1.05)
        ax.set_ylim(-0.05, 1.05)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "invocation_vs_standalone.png", dpi=120)
        plt.close(fig)
