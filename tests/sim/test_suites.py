"""Suites and tasks by name: LIBERO's benchmark suites, BDDL files, helpful errors."""

from __future__ import annotations

import pytest

from core.errors import InvalidInput, UnknownSuite, UnknownTask
from sim.suites import LIBERO_SUITES, get_task, init_states, list_suites, list_tasks, task_from_bddl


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
    assert get_task("bddl", path) == t


def test_missing_bddl_file_is_invalid_input(tmp_path):
    with pytest.raises(InvalidInput) as exc:
        task_from_bddl(str(tmp_path / "nope.bddl"))
    assert exc.value.field == "bddl_path"


def test_libero_tasks_have_fifty_init_states_and_bddl_tasks_none():
    t = get_task("libero_goal", 1)
    states = init_states(t)
    assert states is not None and states.shape[0] == 50
    assert init_states(task_from_bddl(t.bddl_path)) is None
