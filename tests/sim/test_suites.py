"""Suites and tasks by name, through the one registry: LIBERO's benchmark suites, user suites of BDDL
files, helpful errors — and no way for a client's suite or task name to reach a file."""

from __future__ import annotations

import pytest

from core.errors import InvalidInput, UnknownSuite, UnknownTask
from sim.suites import (
    LIBERO_SUITES,
    SuiteRegistry,
    default_suites,
    get_task,
    init_states,
    list_suites,
    list_tasks,
    register_user_suites,
    task_from_bddl,
)


def test_libero_suites_are_listed_with_their_task_counts():
    assert set(LIBERO_SUITES) <= set(list_suites())
    counts = {s: len(list_tasks(s)) for s in LIBERO_SUITES}
    assert counts == {"libero_goal": 10, "libero_10": 10, "libero_90": 90, "libero_spatial": 10,
                      "libero_object": 10}


def test_get_task_by_name_and_by_index_agree():
    by_index = get_task("libero_goal", 0)
    assert get_task("libero_goal", by_index.name) == by_index
    assert get_task("libero_goal", "0") == by_index
    assert by_index.instruction == "open the middle drawer of the cabinet"
    assert by_index.bddl_path.endswith(".bddl")


def test_unknown_suite_suggests_the_closest():
    with pytest.raises(UnknownSuite) as exc:
        list_tasks("libero_gaol")
    assert exc.value.suggestions[0] == "libero_goal"
    assert exc.value.field == "suite"


def test_unknown_task_suggests_the_closest():
    with pytest.raises(UnknownTask) as exc:
        get_task("libero_goal", "open_the_middle_drawer_of_cabinet")
    assert exc.value.suggestions[0] == "open_the_middle_drawer_of_the_cabinet"


def test_task_index_out_of_range_is_invalid_input():
    with pytest.raises(InvalidInput) as exc:
        get_task("libero_10", 10)
    assert exc.value.field == "task"


def test_a_task_from_a_bddl_file_reads_its_language():
    path = get_task("libero_10", 0).bddl_path
    t = task_from_bddl(path)
    assert t.suite == "bddl" and t.instruction == get_task("libero_10", 0).instruction


def test_no_suite_or_task_name_reaches_a_file():
    """The pseudo-suite 'bddl' and a path as a task name are gone: a path is an unknown task, and the
    message is the same whether or not the file exists."""
    path = get_task("libero_10", 0).bddl_path
    with pytest.raises(UnknownSuite):
        get_task("bddl", path)
    for name in (path, path + ".missing.bddl"):  # one file exists, the other does not: the same answer
        with pytest.raises(UnknownTask) as exc:
            get_task("libero_10", name)
        said = exc.value.message.replace(name, "<name>")
        assert said.startswith("unknown task '<name>'") and "exist" not in said and "BDDL" not in said


def test_user_suites_are_registered_from_the_data_home_only(tmp_path):
    source = get_task("libero_10", 0).bddl_path
    folder = tmp_path / "suites" / "my_suite"
    folder.mkdir(parents=True)
    (folder / "kitchen_one.bddl").write_text(open(source).read())
    (tmp_path / "suites" / "libero_10").mkdir()  # a shipped name is never shadowed
    registry = register_user_suites(default_suites(), tmp_path / "suites")
    assert "my_suite" in registry.names() and registry.source("my_suite") == "user"
    task = registry.task("my_suite", "kitchen_one")
    assert task.suite == "my_suite" and task.instruction == get_task("libero_10", 0).instruction
    assert registry.source("libero_10") == "libero" and "my_suite" not in default_suites().names()


def test_a_registry_refuses_a_second_suite_of_the_same_name_and_unsafe_names():
    registry = SuiteRegistry()
    registry.register("mine", lambda: [], source="user")
    with pytest.raises(ValueError, match="already registered"):
        registry.register("mine", lambda: [], source="user")
    with pytest.raises(InvalidInput):
        registry.register("../up", lambda: [], source="user")


def test_missing_bddl_file_is_invalid_input(tmp_path):
    with pytest.raises(InvalidInput) as exc:
        task_from_bddl(str(tmp_path / "nope.bddl"))
    assert exc.value.field == "bddl_path"


def test_libero_tasks_have_fifty_init_states_and_bddl_tasks_none():
    t = get_task("libero_goal", 1)
    states = init_states(t)
    assert states is not None and states.shape[0] == 50
    assert init_states(task_from_bddl(t.bddl_path)) is None
