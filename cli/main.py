"""`roboharness` command line. Every subcommand imports its heavy dependencies lazily."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import Any

EPILOG = """\
examples:
  roboharness demo                         run one scripted-agent episode of roboharness_lh
  roboharness tasks --suite roboharness_lh list the tasks of a suite
  roboharness tasks add my_task.bddl       register a task of your own (suite 'user'; --suite NAME)
  roboharness serve --stdio                MCP over stdio (for Claude Code, Codex, ...)
  roboharness serve --http --port 8765     HTTP API + MCP (streamable HTTP at /mcp) on loopback
  roboharness bench sim --quick            run a benchmark; figures in bench-results/sim.json
"""


def _env_defaults() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
    os.environ.setdefault("TOKENIZERS_PARALLELISM", "false")


def _cmd_serve(args: argparse.Namespace) -> int:
    from server.main import serve

    return serve(stdio=args.stdio, http=args.http, host=args.host, port=args.port)


def _cmd_demo(args: argparse.Namespace) -> int:
    from lab.eval.demo import run_demo

    return run_demo(task=args.task, seed=args.seed, out_dir=args.out, transport=args.transport, suite=args.suite)


def _cmd_replay(args: argparse.Namespace) -> int:
    from lab.eval.replay import replay_main

    return replay_main(args.trace, transport=args.transport)


def _cmd_tasks(args: argparse.Namespace) -> int:
    from sim.suites import list_suites, list_tasks

    if args.action == "add":
        from sim.user_tasks import DEFAULT_SUITE, add_task

        if not args.file:
            raise SystemExit("roboharness tasks add FILE.bddl [--suite NAME]: name the BDDL file to add")
        task = add_task(args.file, args.suite or DEFAULT_SUITE)
        print(f"added {task.suite}/{task.name}: {task.instruction}\n  stored as {task.bddl_path}\n"
              f"  run it: roboharness demo --suite {task.suite} --task {task.name} --seed 0 | roboharness eval "
              f"--suite {task.suite} (layouts sampled by seed: 0-999 dev, 1000 and up test)")
        return 0
    if args.file:
        raise SystemExit(
            f"roboharness tasks: unexpected {args.file!r} (did you mean `roboharness tasks add {args.file}`?)"
        )
    suites = [args.suite] if args.suite else list_suites()
    for suite in suites:
        tasks = list_tasks(suite)
        print(f"{suite} ({len(tasks)} tasks)")
        for t in tasks:
            print(f"  {t.name:55s} {t.instruction}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from lab.benchmarks import BENCHMARKS, DESCRIPTIONS, load_benchmark
    from lab.report import write_report

    if args.list or not args.name:
        for name in BENCHMARKS:
            print(f"  {name:14s} {DESCRIPTIONS[name]}")
        print(f"  {'all':14s} every benchmark above in turn, each in its own process, timed")
        return 0
    if args.name == "all":
        from lab.bench.every import run_every

        report = run_every(list(BENCHMARKS), quick=args.quick)
    else:
        report = load_benchmark(args.name)(quick=args.quick)
    path = write_report(report, quick=args.quick)
    print(f"## {report.name}{' (quick)' if args.quick else ''}\n")
    print(report.table())
    for note in report.notes:
        print(f"\n- {note}")
    print(f"\nfigures: {path}")
    return 1 if args.name == "all" and report.figures["failed"] else 0  # one that did not finish fails `bench all`


def _cmd_eval(args: argparse.Namespace) -> int:
    from lab.eval.run import main as eval_main

    return eval_main(args)


def _cmd_train(args: argparse.Namespace) -> int:
    from lab.train.trainers import DEMO_TRAINERS, TRAINERS, load_trainer

    if args.name == "list":
        print("\n".join(TRAINERS))
        return 0
    # only the resumable trainers (bc_libero) take a time budget; the others run to the end
    extra: dict[str, Any] = {"budget_min": args.budget_min} if args.budget_min is not None else {}
    if args.name in DEMO_TRAINERS:
        from lab.executor import make_executor

        with make_executor(args.executor, workers=args.workers, address=args.address) as executor:
            return int(load_trainer(args.name)(tiny=args.tiny, seed=args.seed, out=args.out, executor=executor,
                                               **extra) or 0)
    if args.executor != "pool" or args.workers > 1 or args.address:
        raise SystemExit(f"{args.name} collects no demonstrations: --executor, --workers and --address are for "
                         f"{', '.join(DEMO_TRAINERS)}")
    return int(load_trainer(args.name)(tiny=args.tiny, seed=args.seed, out=args.out, **extra) or 0)


def _cmd_serve_policy(args: argparse.Namespace) -> int:
    from policies.remote_server import serve_policy

    return serve_policy(args.name, host=args.host, port=args.port)


def _cmd_memory(args: argparse.Namespace) -> int:
    from cli.memory import memory_main

    return memory_main(args)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="roboharness",
        description="RoboHarness: an MCP/HTTP tool server through which an LLM agent orchestrates "
        "heterogeneous robot policies (TAMP, learned, remote) in LIBERO/MuJoCo simulation.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    s = sub.add_parser("serve", help="serve the tools over MCP (stdio or streamable HTTP) and HTTP")
    mode = s.add_mutually_exclusive_group()
    mode.add_argument("--stdio", action="store_true", help="MCP over stdio (default)")
    mode.add_argument("--http", action="store_true", help="HTTP API + MCP at /mcp")
    s.add_argument("--host", default="127.0.0.1", help="bind address (non-loopback needs ROBOHARNESS_TOKEN)")
    s.add_argument("--port", type=int, default=8765)
    s.set_defaults(func=_cmd_serve)

    d = sub.add_parser("demo", help="run one scripted-agent episode end to end; saves video, trace, report")
    d.add_argument("--suite", default="roboharness_lh", help="roboharness_lh or a user suite (roboharness tasks add)")
    d.add_argument("--task", default=None,
                   help="task name or a unique prefix such as lh07 (default: lh09_side_center_bowls, or a user "
                        "suite's first task)")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--out", default="runs/demo", help="output folder")
    d.add_argument("--transport", choices=["memory", "stdio", "http"], default="memory",
                   help="MCP transport between agent and server (memory = in-process client session)")
    d.set_defaults(func=_cmd_demo)

    r = sub.add_parser("replay", help="re-issue a saved trace's tool calls and check the episode reproduces")
    r.add_argument("trace", help="trace.json written by demo or eval")
    r.add_argument("--transport", choices=["memory", "stdio"], default="memory")
    r.set_defaults(func=_cmd_replay)

    t = sub.add_parser("tasks", help="list task suites and their tasks, or add a task of your own (a BDDL file)")
    t.add_argument("action", nargs="?", choices=["list", "add"], default="list",
                   help="list (default) or add FILE.bddl: validate it with LIBERO's parser and register it")
    t.add_argument("file", nargs="?", default=None, help="the BDDL file to add")
    t.add_argument("--suite", default=None, help="the suite to list, or to add to (default for add: 'user')")
    t.set_defaults(func=_cmd_tasks)

    b = sub.add_parser("bench", help="run a benchmark: bench-results/NAME.json plus a Markdown table")
    b.add_argument("name", nargs="?", help="a benchmark (--list names them), or 'all'")
    b.add_argument("--quick", action="store_true", help="a small version, under a minute")
    b.add_argument("--list", action="store_true", help="list the benchmarks")
    b.set_defaults(func=_cmd_bench)

    e = sub.add_parser("eval", help="evaluate suites and ablations through the scripted agent")
    e.add_argument("--suite", default="roboharness_lh",
                   help="roboharness_lh, 'libero' (LIBERO's four standard suites: spatial, object, goal, 10), "
                        "libero_goal, libero_90, ..., a user suite, or 'perturbation' (libero_goal under the "
                        "seven perturbation categories)")
    e.add_argument("--split", choices=["test", "dev"], default="test",
                   help="which starts: test (LIBERO fixed initial states 25-49, sampled seeds 1000..; what is "
                        "reported) or dev (states 0-24, seeds 0-999; what is developed and tuned on)")
    e.add_argument("--episodes", type=int, default=5,
                   help="episodes per task: LIBERO's initial states / the sampled seeds of the split, in order")
    e.add_argument("--task", action="append", default=None, help="only this task class (repeatable)")
    e.add_argument("--category", action="append", default=None,
                   help="perturbation suite: only this category (repeatable; robot_init, language, layout, "
                        "background, lighting, camera, sensor_noise)")
    e.add_argument(
        "--ablation",
        action="append",
        default=None,
        help="full, no_understanding, no_routing_checks, no_bridge, no_evolution, only:<policy> (repeatable)",
    )
    e.add_argument("--workers", type=int, default=1,
                   help="parallel episode processes (each builds its own server); with --executor ray and no "
                        "--address, the CPUs of the local Ray cluster started for the run")
    e.add_argument("--executor", choices=["pool", "ray"], default="pool",
                   help="pool: a local process pool (default); ray: each episode a Ray task")
    e.add_argument("--address", default=None,
                   help="the Ray cluster to run on: auto (a cluster started here with `ray start`, or "
                        "RAY_ADDRESS) or ray://HOST:PORT; default: a local cluster for this run")
    e.add_argument("--episode-cpus", type=float, default=1.0, help="CPUs a Ray task requests for one episode")
    e.add_argument("--episode-memory-gb", type=float, default=3.0,
                   help="memory a Ray task requests for one episode (a LIBERO env with cameras: 2.4-3.3 GB)")
    e.add_argument("--seed", type=int, default=0,
                   help="skip this many starts of the split (--seed 2: test initial states from 27, seeds from 1002)")
    e.add_argument("--out", default="runs/eval", help="results.jsonl (resumable), summary.json, tables.md, PNGs")
    e.add_argument("--shared-home", action="store_true",
                   help="run every ablation in the current data home instead of a private copy per ablation "
                        "(they then learn from each other's rollouts and evolution)")
    e.add_argument("--no-traces", action="store_true",
                   help="do not keep each episode's trace.json and report under --out/episodes/<ablation>/<task>/"
                        "seed<k>/ (kept by default: `roboharness replay` re-runs one)")
    e.set_defaults(func=_cmd_eval)

    tr = sub.add_parser("train", help="regenerate a shipped policy weight file with a fixed seed")
    tr.add_argument("name", help="what to train (`roboharness train list` lists them)")
    tr.add_argument("--tiny", action="store_true", help="a tiny run that proves the pipeline (CI)")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--out", default=None)
    tr.add_argument("--budget-min", type=float, default=None,
                    help="stop after this many minutes and say so; rerun to resume (bc_libero)")
    tr.add_argument("--executor", choices=["pool", "ray"], default="pool",
                    help="where the demonstrations are recorded: pool (this machine) or ray (a Ray cluster)")
    tr.add_argument("--workers", type=int, default=1, help="parallel demonstration processes (one scene or task each)")
    tr.add_argument("--address", default=None, help="with --executor ray: auto or ray://HOST:PORT")
    tr.set_defaults(func=_cmd_train)

    sp = sub.add_parser("serve-policy", help="serve a local policy over the openpi websocket protocol")
    sp.add_argument("name")
    sp.add_argument("--host", default="127.0.0.1")
    sp.add_argument("--port", type=int, default=8000)
    sp.set_defaults(func=_cmd_serve_policy)

    m = sub.add_parser("memory", help="memory bank: seed, stats, check, copy")
    m.add_argument("action", choices=["seed", "stats", "check", "copy"])
    m.add_argument("--db", default=None,
                   help="a SQLite path or a postgresql:// URL (default: $ROBOHARNESS_MEMORY_URL, "
                        "$ROBOHARNESS_MEMORY_DB, $ROBOHARNESS_HOME/memory.sqlite)")
    m.add_argument("--to", default=None, help="copy: the empty bank to copy into (a path or a postgresql:// URL)")
    m.add_argument("--quick", action="store_true")
    m.add_argument("--executor", choices=["pool", "ray"], default="pool", help="seed: where the rollouts run")
    m.add_argument("--workers", type=int, default=1, help="seed: parallel rollout processes (or local Ray CPUs)")
    m.add_argument("--address", default=None, help="seed with --executor ray: auto or ray://HOST:PORT")
    m.set_defaults(func=_cmd_memory)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    _env_defaults()
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    from core.errors import RoboHarnessError

    try:
        return int(args.func(args) or 0)
    except RoboHarnessError as exc:
        print(f"roboharness: error [{exc.code}]: {exc.message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("roboharness: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
