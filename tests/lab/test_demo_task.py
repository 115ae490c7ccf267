"""`roboharness demo --task`: a unique prefix of a roboharness_lh task name is enough."""

import pytest

from lab.eval.demo import DEFAULT_TASK, resolve_task


def test_a_unique_prefix_names_its_task_and_a_full_name_is_itself() -> None:
    assert resolve_task("lh07") == "lh07_stove_bowl_wine"
    assert resolve_task("lh02_pan_stove") == "lh02_pan_stove"
    assert resolve_task(None) == DEFAULT_TASK


@pytest.mark.parametrize("name,says", [("lh", "matches 10 tasks"), ("kitchen", "matches no task")])
def test_an_ambiguous_or_unknown_name_is_a_clear_error(name: str, says: str) -> None:
    with pytest.raises(SystemExit) as err:
        resolve_task(name)
    assert says in str(err.value) and "lh09_side_center_bowls" in str(err.value)
