"""bc_articulated's recipe: which articulated stages of the roboharness_lh classes it has demos of,
from which starts, and that demo specs keep their cache identity. Pure data; no simulator."""

from __future__ import annotations

import re

from policies.learned.dataset import DemoSpec
from policies.learned.recipes import LH, RECIPES, lh_articulated_specs
from policies.learned.training import demo_cache_path
from sim.lh_suite import lh_tasks
from sim.subtasks import ARTICULATED_SKILLS, Subtask


def _stages(task: str) -> str:
    by_name = {t.name: t for t in lh_tasks()}
    return " ".join(p for stage in by_name[task].stages for p in stage)


def test_each_lh_articulated_spec_is_a_stage_of_its_class():
    for spec in lh_articulated_specs():
        assert spec.subtask.skill in ARTICULATED_SKILLS
        assert spec.subtask.predicate in _stages(str(spec.task)), spec.key


def test_the_failed_lh_stages_of_session_one_all_have_demos():
    covered = {(str(s.task), s.subtask.skill, s.subtask.obj) for s in RECIPES["bc_articulated"].specs if s.suite == LH}
    assert covered >= {
        ("lh01_drawer_bowls", "open", "wooden_cabinet_1_top_region"),
        ("lh05_drawer_ketchup", "close", "wooden_cabinet_1_top_region"),
        ("lh02_pan_stove", "turn_on", "flat_stove_1"),
        ("lh07_stove_bowl_wine", "turn_on", "flat_stove_1"),
        ("lh04_microwave_bowls", "close", "microwave_1"),
    }


def test_stages_after_another_policy_start_some_demos_from_a_moved_arm():
    # lh07 turns the stove on after TAMP put a bowl on it: every demo there starts with the hand moved.
    lh07 = [s for s in lh_articulated_specs() if s.task == "lh07_stove_bowl_wine"]
    assert lh07 and all(s.arm_start is not None for s in lh07)
    for s in lh_articulated_specs():
        if s.arm_start is not None:
            lo, hi = s.arm_start
            assert all(a <= b for a, b in zip(lo, hi, strict=True)) and lo[2] > 0.1  # above the part
    # A moved-arm spec is its own data set: its key (cache entry, training_specs) differs.
    keys = [s.key for s in RECIPES["bc_articulated"].specs]
    assert len(set(keys)) == len(keys)


def test_closing_gets_more_demos_than_opening_in_libero_goal():
    goal = [s for s in RECIPES["bc_articulated"].specs if s.suite == "libero_goal"]
    n = {}
    for s in goal:
        n[s.subtask.skill] = n.get(s.subtask.skill, 0) + s.n
    assert n["close"] > n["open"]


def test_a_spec_without_an_arm_start_keeps_its_demo_cache_entry():
    spec = DemoSpec("libero_goal", "put_the_bowl_on_the_plate", Subtask("turn_on", "flat_stove_1"), 15)
    # The repr (hence the cache digest) written out as the dataclass default had it before arm_start.
    assert repr(spec) == ("DemoSpec(suite='libero_goal', task='put_the_bowl_on_the_plate', subtask=Subtask("
                          "skill='turn_on', obj='flat_stove_1', target=None, instruction=''), n=15, "
                          "set_joints=(), max_steps=400)")
    moved = DemoSpec(spec.suite, spec.task, spec.subtask, 15, arm_start=((0, 0, 0.1), (0, 0, 0.2)))
    assert demo_cache_path(moved, 0, (0.0,)) != demo_cache_path(spec, 0, (0.0,))
    assert re.search(r"arm_start=", repr(moved))

