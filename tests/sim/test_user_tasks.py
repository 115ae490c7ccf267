"""User suites: a BDDL file validated with LIBERO's parser is registered by name and listed with the
suites; a malformed one is refused naming what is wrong, and nothing is registered; a client of the
server names registered tasks only, never a path."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from core.errors import InvalidInput, RoboHarnessError
from core.paths import PROJECT_ROOT
from sim.suites import get_task, installed_suites, list_suites, list_tasks
from sim.user_tasks import add_task, tasks_root, user_suites

EXAMPLE = PROJECT_ROOT / "examples" / "user_tasks" / "cheese_drawer_stove.bddl"


@pytest.fixture(autouse=True)
def home(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path / "home"))
    return tmp_path / "home"


def variant(tmp_path: Path, name: str, old: str = "", new: str = "") -> Path:
    path = tmp_path / f"{name}.bddl"
    path.write_text(EXAMPLE.read_text().replace(old, new) if old else EXAMPLE.read_text())
    return path


def test_a_valid_file_is_registered_and_listed_with_the_suites(tmp_path) -> None:
    task = add_task(EXAMPLE, "my_tasks")
    assert (task.suite, task.name, task.index) == ("my_tasks", "cheese_drawer_stove", 0)
    assert task.instruction.startswith("put the cream cheese in the open top drawer")
    assert Path(task.bddl_path).read_text() == EXAMPLE.read_text() and Path(task.bddl_path).is_relative_to(tasks_root())
    assert list_suites()[-1] == "my_tasks" and [t.name for t in list_tasks("my_tasks")] == ["cheese_drawer_stove"]
    assert get_task("my_tasks", "cheese_drawer_stove") == get_task("my_tasks", 0)
    add_task(variant(tmp_path, "another"), "my_tasks")
    assert [t.name for t in list_tasks("my_tasks")] == ["another", "cheese_drawer_stove"]  # name order, indexed


@pytest.mark.parametrize(
    ("old", "new", "field", "says"),
    [
        ("(:goal", "(:goal (", "bddl_path", "LIBERO's parser refused it"),
        (
            "cream_cheese_1 - cream_cheese",
            "cream_cheese_1 - cream_cake",
            "objects",
            "'cream_cake' is not a LIBERO object",
        ),
        ("(TurnOn flat_stove_1)", "(TurnOn oven_1)", "goal", "names ['oven_1']"),
        ("(TurnOn flat_stove_1)", "(Heat flat_stove_1)", "goal", "unknown predicate"),
        (
            "(Close wooden_cabinet_1_top_region)",
            "(Close wooden_cabinet_1_top_region plate_1)",
            "goal",
            "number of arguments",
        ),
        (
            "(problem LIBERO_Kitchen_Tabletop_Manipulation)",
            "(problem My_Kitchen)",
            "problem",
            "no LIBERO problem class",
        ),
        (
            "(:language Put the cream cheese in the open top drawer, close the drawer, and turn on the stove.)",
            "(:language)",
            "language",
            "no (:language",
        ),
        (
            "(On plate_1 kitchen_table_plate_init_region)",
            "(On plate_1 kitchen_table_bench_region)",
            "init",
            "kitchen_table_bench_region",
        ),
    ],
)
def test_a_malformed_file_is_refused_with_what_is_wrong_and_nothing_registered(tmp_path, old, new, field, says):
    path = variant(tmp_path, "broken", old, new)
    assert path.read_text() != EXAMPLE.read_text()
    with pytest.raises(InvalidInput, match=re.escape(says)) as err:
        add_task(path, "my_tasks")
    assert err.value.field == field
    assert user_suites() == [] and "my_tasks" not in list_suites()
    assert not list(tasks_root().rglob("*.bddl")) if tasks_root().exists() else True


def test_names_that_would_clash_or_escape_are_refused(tmp_path) -> None:
    with pytest.raises(InvalidInput, match="built-in suite"):
        add_task(EXAMPLE, "libero_goal")
    with pytest.raises(InvalidInput) as err:
        add_task(EXAMPLE, "../elsewhere")
    assert err.value.field == "suite"
    with pytest.raises(InvalidInput, match="not a .bddl file"):
        add_task(tmp_path / "missing.bddl", "my_tasks")
    add_task(EXAMPLE, "my_tasks")
    with pytest.raises(InvalidInput, match="already has a task 'cheese_drawer_stove'"):
        add_task(EXAMPLE, "my_tasks")


def test_every_shipped_task_file_passes_the_same_validation() -> None:
    from sim.suites import LH_SUITE, LIBERO_SUITES
    from sim.user_tasks import _parse

    files = [Path(t.bddl_path) for s in (*LIBERO_SUITES, LH_SUITE) for t in list_tasks(s)]
    assert len(files) == 140
    for f in files:
        _parse(f)


def test_the_cli_adds_a_task_and_reports_a_bad_one(tmp_path, capsys) -> None:
    from cli.main import main

    assert main(["tasks", "add", str(EXAMPLE), "--suite", "my_tasks"]) == 0
    assert "added my_tasks/cheese_drawer_stove" in capsys.readouterr().out
    assert main(["tasks", "--suite", "my_tasks"]) == 0
    assert "cheese_drawer_stove" in capsys.readouterr().out
    bad = variant(tmp_path, "bad", "cream_cheese_1 - cream_cheese", "cream_cheese_1 - cream_cake")
    assert main(["tasks", "add", str(bad), "--suite", "my_tasks"]) == 2
    assert "cream_cake" in capsys.readouterr().err


def test_an_mcp_client_names_registered_tasks_and_cannot_pass_a_path(tmp_path) -> None:
    from tools.sessions import SessionManager

    add_task(EXAMPLE, "my_tasks")
    sessions = SessionManager(max_sessions=1, suites=installed_suites())  # what a server starts with
    assert "my_tasks" in sessions.list_suites()
    assert sessions.get_task("my_tasks", "cheese_drawer_stove").name == "cheese_drawer_stove"
    for suite, task in (
        ("bddl", str(EXAMPLE)),
        ("my_tasks", str(EXAMPLE)),
        ("my_tasks", "../my_tasks/cheese_drawer_stove"),
        ("roboharness_lh", str(EXAMPLE)),
    ):
        with pytest.raises(RoboHarnessError):  # an unknown suite, or no such task: never a file read
            sessions.get_task(suite, task)


def test_an_evaluation_of_a_user_suite_runs_sampled_layouts_on_the_splits_seeds() -> None:
    from lab.eval.run import make_jobs

    add_task(EXAMPLE, "my_tasks")
    jobs = make_jobs("my_tasks", 3, ["full"], 0)
    assert [(j.suite, j.seed, j.init_state) for j in jobs] == [("my_tasks", s, None) for s in (1000, 1001, 1002)]
    assert [j.seed for j in make_jobs("my_tasks", 2, ["full"], 0, split="dev")] == [0, 1]


@pytest.mark.sim
def test_a_user_task_builds_its_scene_sampled_by_seed_through_start_session(tmp_path) -> None:
    import anyio
    from mcp import Client

    from server.main import build_mcp

    add_task(EXAMPLE, "my_tasks")
    server = build_mcp()

    async def main() -> None:
        async with Client(server) as client:
            started = (await client.call_tool("start_session", {"suite": "my_tasks", "task": "cheese_drawer_stove",
                                                                "seed": 3})).structured_content
            assert {"cream_cheese_1", "wooden_cabinet_1", "flat_stove_1"} <= set(started["objects"])
            scene = (await client.call_tool("describe_scene", {"session_id": started["session_id"]})).structured_content
            top = next(r for r in scene["regions"] if r["name"] == "wooden_cabinet_1_top_region")
            assert top["state"] == "open"  # the file's (Open ...) init
            await client.call_tool("end_session", {"session_id": started["session_id"]})

    try:
        anyio.run(main)
    finally:
        server.context.service("sessions").close_all()
