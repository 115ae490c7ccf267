"""The memory seed plan holds the roboharness_lh articulated stages bc_articulated has demonstrations of."""

from __future__ import annotations

from lab.train.recipes import LH, lh_articulated_specs
from sim.subtasks import ARTICULATED_SKILLS


def test_the_memory_seed_plan_holds_the_lh_articulated_stages_bc_articulated_was_trained_on():
    from lab.seed import SEED_PLAN

    trained = {(str(s.task), s.subtask.skill, s.subtask.obj) for s in lh_articulated_specs()}
    items = [i for i in SEED_PLAN if i.suite == LH and i.skill in ARTICULATED_SKILLS]
    assert {(i.task, i.skill, i.obj) for i in items} == trained
    assert all(i.policies == ("bc_articulated",) for i in items)
