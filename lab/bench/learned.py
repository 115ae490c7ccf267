"""The learned policies' rows of the capability benchmark: success per trained skill, in and out of
their training distribution, measured in real LIBERO sessions.

    bench_rows(quick=False)            -> list of row dicts (runs the simulator; ~minutes per policy)
    shipped_rows()                     -> the rows measured for the shipped weights (stored JSON)
    python -m lab.bench.learned [--quick] [--policy NAME] [--store]
    python -m lab.bench.learned --policy NAME --weights PATH [--case KEY] [--rows-out FILE]
        (another weight file, e.g. a retrained one, on the shipped weights' cases; never stored)

Each row: policy, skill, object, target, scene, condition ("default" or "<category>@<severity>"),
distribution ("in_distribution" | "unseen_scene" | "unseen_object" | "perturbed_start" |
"unseen_wording"), episodes, successes, success_rate, mean_steps_success, seeds, failure_reasons.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from core.paths import WEIGHTS_DIR, data_home
from lab.dev_starts import MEASURE_SEED0
from lab.train.dataset import DemoSpec
from lab.train.evaluate import EvalCase, evaluate_cases
from lab.train.recipes import GOAL_SCENE, RECIPES
from policies.cards import kind_of
from policies.learned.policy import ArticulatedBCPolicy, PickPlaceBCPolicy
from sim.subtasks import Subtask

LEARNED_POLICIES = ("bc_articulated", "bc_pickplace")
ROBOT_INIT_SEVERITY = 0.5


def _factory(name: str, weights: str | Path | None = None) -> Callable[[], Any]:
    """The policy class of ``name``; with ``weights``, one that loads that file instead of the shipped one."""
    import functools


    cls = {"bc_articulated": ArticulatedBCPolicy, "bc_pickplace": PickPlaceBCPolicy}[name]
    return cls if weights is None else functools.partial(cls, weights)


def select_cases(cases: list[EvalCase], keys: list[str] | None) -> list[EvalCase]:
    """The cases whose spec key contains one of ``keys`` (all when none are given)."""
    if not keys:
        return cases
    return [c for c in cases if any(k in c.spec.key for k in keys)]


def _retarget(spec: DemoSpec, n: int = 0) -> DemoSpec:
    return dataclasses.replace(spec, n=n)


def trained_specs(name: str) -> tuple[DemoSpec, ...]:
    """The recipe's specs that the shipped weight file actually has demonstrations of."""
    from policies.learned.model import load_weights

    path = WEIGHTS_DIR / f"{name}.pt"
    if not path.exists():
        return RECIPES[name].specs
    _, meta = load_weights(path)
    have = set(meta.get("training_specs", []))
    return tuple(s for s in RECIPES[name].specs if s.key in have)


def _skill_group(s: DemoSpec) -> str:
    """The skill a spec's episodes count toward: drawer levels share one, a named start is its own."""
    return s.subtask.skill + (":drawer" if "cabinet" in s.subtask.obj else "") + (f"+{s.variant}" if s.variant else "")


def _per_skill_episodes(specs: tuple[DemoSpec, ...], per_skill: int) -> dict[str, int]:
    """Episodes per spec so that each *skill* gets at least ``per_skill`` (drawer levels share it; a
    spec with a named start, ``DemoSpec.variant``, counts as its own skill, so adding one leaves the
    other rows' episode counts as they were)."""
    count: dict[str, int] = {}
    for s in specs:
        count[_skill_group(s)] = count.get(_skill_group(s), 0) + 1
    return {s.key: -(-per_skill // count[_skill_group(s)]) for s in specs}


def in_distribution(name: str, per_skill: int = 10, suite: str | None = None) -> list[EvalCase]:
    """Each trained spec (one the shipped weights have demos of) from its start, on held-out initial
    layouts of its scene; ``suite`` keeps only that suite's specs (and shares ``per_skill`` among them)."""
    specs = tuple(s for s in trained_specs(name) if suite is None or s.suite == suite)
    n = _per_skill_episodes(specs, per_skill)
    return [EvalCase(_retarget(s), label="in_distribution", n=n[s.key]) for s in specs]


def out_of_distribution(name: str, n: int = 5) -> list[EvalCase]:
    """Cases outside a recipe's data: other scenes and parts, other objects, other skills."""
    if name == "bc_articulated":
        return [
            EvalCase(DemoSpec("libero_90", "KITCHEN_SCENE10_close_the_top_drawer_of_the_cabinet",
                              Subtask("close", "wooden_cabinet_1_top_region"), 0), label="unseen_scene", n=n),
            EvalCase(DemoSpec("libero_90", "KITCHEN_SCENE3_turn_on_the_stove",
                              Subtask("turn_on", "flat_stove_1"), 0), label="unseen_scene", n=n),
            EvalCase(DemoSpec(*GOAL_SCENE, Subtask("open", "wooden_cabinet_1_bottom_region"), 0),
                     label="unseen_part", n=n),
            EvalCase(DemoSpec(*GOAL_SCENE, Subtask("pick_place_on", "cream_cheese_1", "akita_black_bowl_1"), 0),
                     label="unseen_object", n=n),
        ]
    return [
        EvalCase(DemoSpec(*GOAL_SCENE, Subtask("open", "wooden_cabinet_1_middle_region"), 0),
                 label="unseen_skill", n=n),
        EvalCase(DemoSpec("libero_90", "KITCHEN_SCENE7_put_the_white_bowl_on_the_plate",
                          Subtask("pick_place_on", "white_bowl_1", "plate_1"), 0), label="unseen_object", n=n),
    ]


def perturbed_starts(name: str, n: int = 5) -> list[EvalCase]:
    """One trained spec per skill again, from the robot-initialisation perturbation (joint offsets)."""
    seen: set[str] = set()
    out = []
    for s in trained_specs(name):
        if s.subtask.skill in seen:
            continue
        seen.add(s.subtask.skill)
        out.append(EvalCase(_retarget(s), "robot_init", ROBOT_INIT_SEVERITY, "perturbed_start", n=n))
    return out


def cases_for(name: str, quick: bool = False, suite: str | None = None, per_skill: int = 10) -> list[EvalCase]:
    """In-distribution cases, then out-of-distribution ones and perturbed starts (quick: 2 cases)."""
    if quick:
        return [EvalCase(c.spec, c.condition, c.severity, c.label, n=2) for c in in_distribution(name)[:2]]
    if suite is not None:  # one suite's trained specs only (e.g. to measure two suites in parallel)
        return in_distribution(name, per_skill, suite)
    return in_distribution(name, per_skill) + out_of_distribution(name) + perturbed_starts(name)


def bench_rows(quick: bool = False, policies: tuple[str, ...] = LEARNED_POLICIES,
               n: int | None = None, seed: int = MEASURE_SEED0) -> list[dict[str, Any]]:
    """Measure the learned policies now (quick: 2 cases, 2 episodes each, per policy); ``n``
    overrides every case's episode count."""
    episodes = n if n is not None else 10
    rows: list[dict[str, Any]] = []
    for name in policies:
        cases = cases_for(name, quick)
        if n is not None:
            cases = [EvalCase(c.spec, c.condition, c.severity, c.label, n=n) for c in cases]
        rows += evaluate_cases(_factory(name), cases, n=episodes, seed=seed)
    return rows


def card_statistics(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """A learned policy's card figures from its measured in-distribution rows: ``per_subtask`` one row
    per kind of subtask (a skill on object kinds) per scene (the suite), starts from the default and
    from the moved-arm boxes summed, a named start (re-opening a drawer part way open) apart; and
    ``per_skill`` the in-distribution ones summed per skill (``<skill>[_<variant>]@<suite>``, libero_goal
    bare); outside its data, rows say where it fails. Kinds
    and suites, not tasks and instances: a row per lh class and instance would spell out its plan."""
    per_subtask: dict[tuple[str, str, str, str | None], dict[str, Any]] = {}
    per_skill: dict[str, dict[str, Any]] = {}
    for r in rows:
        if r["condition"].split("+")[0] != "default":  # perturbed starts are rows of the eval file only
            continue
        suite = r["scene"].split("/")[0]
        variant = next((c for c in r["condition"].split("+")[1:] if c != "arm_start"), "")
        if r.get("distribution") == "in_distribution":
            skill = r["skill"] + (f"_{variant}" if variant else "")
            agg = per_skill.setdefault(skill + ("" if suite == GOAL_SCENE[0] else f"@{suite}"),
                                       {"attempts": 0, "successes": 0})
            agg["attempts"] += int(r["episodes"])
            agg["successes"] += int(r["successes"])
        if variant:
            continue
        key = (suite, r["skill"], kind_of(r["object"]), kind_of(r["target"]) if r.get("target") else None)
        row = per_subtask.setdefault(key, {"scene": key[0], "skill": key[1], "object": key[2], "target": key[3],
                                           "attempts": 0, "successes": 0})
        row["attempts"] += int(r["episodes"])
        row["successes"] += int(r["successes"])
    for v in per_skill.values():
        v["success_rate"] = round(v["successes"] / v["attempts"], 3)
    return {"per_skill": per_skill, "per_subtask": [{k: v for k, v in r.items() if v is not None}
                                                    for r in per_subtask.values()]}


def eval_path(name: str) -> Path:
    return WEIGHTS_DIR / f"{name}.eval.json"


def shipped_rows(policies: tuple[str, ...] = LEARNED_POLICIES) -> list[dict[str, Any]]:
    """The rows measured for the shipped weights (written by ``--store``); [] where none were stored."""
    rows: list[dict[str, Any]] = []
    for name in policies:
        p = eval_path(name)
        if p.exists():
            rows += json.loads(p.read_text())["rows"]
    return rows


def store_row(name: str, row: dict[str, Any], seed: int) -> None:
    """Add (or replace) one measured row in policies/weights/NAME.eval.json (under a file lock, so two
    measuring processes can share the file)."""
    import fcntl

    path = eval_path(name)
    key = (row["skill"], row["object"], row.get("target"), row["scene"], row["condition"])

    lock_path = data_home() / f"{name}.eval.lock"
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        doc = json.loads(path.read_text()) if path.exists() else {}
        keep = [r for r in doc.get("rows", [])
                if (r["skill"], r["object"], r.get("target"), r["scene"], r["condition"]) != key]
        doc.update({"policy": name, "seed": seed, "rows": keep + [row]})  # other keys (notes) are kept
        path.write_text(json.dumps(doc, indent=1))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", action="append", choices=LEARNED_POLICIES)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--n", type=int, default=None)
    ap.add_argument("--seed", type=int, default=MEASURE_SEED0,
                    help="first episode seed (dev split: seeds and initial states of lab.dev_starts)")
    ap.add_argument("--only", choices=("in", "ood", "perturbed"), default=None)
    ap.add_argument("--store", action="store_true", help="write policies/weights/NAME.eval.json")
    ap.add_argument("--max-steps", type=int, default=None, help="step budget (default: the policy's horizon)")
    ap.add_argument("--suite", default=None, help="only the trained specs of this suite (in-distribution)")
    ap.add_argument("--per-skill", type=int, default=10, help="in-distribution episodes per skill")
    ap.add_argument("--weights", default=None,
                    help="evaluate this weight file (e.g. a retrained one) on the shipped weights' cases")
    ap.add_argument("--case", action="append", default=None,
                    help="only cases whose spec key contains this (repeatable), e.g. 'plate_1@libero_goal'")
    ap.add_argument("--rows-out", default=None, help="also write the full rows to this JSON file")
    ap.add_argument("--card", action="store_true",
                    help="print the card's per_skill and per_subtask figures from the stored rows; run nothing")
    args = ap.parse_args(argv)
    if args.card:
        for name in tuple(args.policy or LEARNED_POLICIES):
            print(f"# {name}\n" + yaml.safe_dump(card_statistics(shipped_rows((name,))), sort_keys=False, width=140))
        return 0
    if args.weights is not None and len(args.policy or LEARNED_POLICIES) != 1:
        ap.error("--weights is one policy's weight file: name that policy with one --policy")
    if args.weights is not None and args.store:
        ap.error("--store records the shipped weights' rows; it cannot be combined with --weights")
    if args.weights is not None and not Path(args.weights).exists():
        ap.error(f"--weights: no such file {args.weights}")
    all_rows: list[dict[str, Any]] = []
    for name in tuple(args.policy or LEARNED_POLICIES):
        cases = cases_for(name, args.quick, args.suite, args.per_skill)
        if args.only:
            want = {"in": {"in_distribution"},
                    "ood": {"unseen_scene", "unseen_object", "unseen_skill", "unseen_part"},
                    "perturbed": {"perturbed_start"}}[args.only]
            cases = [c for c in cases if c.label in want]
        cases = select_cases(cases, args.case)
        if args.n is not None:
            cases = [EvalCase(c.spec, c.condition, c.severity, c.label, n=args.n) for c in cases]
        def keep(row: dict[str, Any], name: str = name) -> None:
            store_row(name, row, args.seed)

        rows = evaluate_cases(_factory(name, args.weights), cases, n=10, seed=args.seed,
                              max_steps=args.max_steps, on_row=keep if args.store else None)
        for r in rows:
            print(json.dumps({k: r[k] for k in ("policy", "skill", "object", "scene", "condition",
                                                "distribution", "successes", "episodes")}))
        all_rows += [{**r, "weights": str(args.weights or WEIGHTS_DIR / f"{name}.pt")} for r in rows]
    if args.rows_out:
        Path(args.rows_out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.rows_out).write_text(json.dumps(all_rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
