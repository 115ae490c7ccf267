"""bc_pickplace's recipe: which roboharness_lh subtasks it is given demonstrations of, and how they are
worded. Pure data checks against the suite's BDDL files; no simulator."""

from __future__ import annotations

import re

import pytest

from lab.train.recipes import GOAL_SCENE, LH_PICKPLACE, LH_SUITE, RECIPES, lh_pickplace_specs
from policies.learned.instructions import instructions_for
from sim.lh_suite import lh_tasks
from sim.subtasks import PICK_PLACE_SKILLS, Subtask

TAMP_OBJECTS = ("akita_black_bowl", "plate", "cream_cheese")  # policies/tamp/objects.yaml


def _bddl(task: str) -> str:
    by_name = {t.name: t for t in lh_tasks()}
    assert task in by_name, f"{task} is not a roboharness_lh class"
    with open(by_name[task].bddl_path) as f:
        return f.read()


def test_pickplace_keeps_its_libero_goal_demos_and_adds_lh_scenes() -> None:
    specs = RECIPES["bc_pickplace"].specs
    scenes = {(s.suite, s.task) for s in specs}
    assert GOAL_SCENE in scenes
    assert sum(s.suite == LH_SUITE for s in specs) == len(LH_PICKPLACE) >= 8
    assert len({s.key for s in specs}) == len(specs), "two specs would share one demo cache entry"
    assert all(s.subtask.skill in PICK_PLACE_SKILLS for s in specs)


@pytest.mark.parametrize("spec", lh_pickplace_specs(), ids=lambda s: s.key)
def test_each_lh_spec_names_things_of_its_own_class_scene(spec) -> None:  # type: ignore[no-untyped-def]
    text = _bddl(str(spec.task))
    st: Subtask = spec.subtask
    assert re.search(rf"\b{st.obj}\b", text), f"{st.obj} is not an object of {spec.task}"
    assert st.target is not None
    owner = re.sub(r"_(top_side|top_region|contain_region|cook_region)$", "", st.target)
    assert re.search(rf"\b{owner}\b", text), f"{st.target} is not in {spec.task}"
    for joint, lo, hi in spec.set_joints:
        assert joint.startswith(owner) and lo < hi


def test_every_lh_spec_is_outside_what_tamp_models() -> None:
    """The learned policy is given the lh work TAMP cannot do: an object outside its set, or a
    target it has no placement for (inside a drawer or tray, onto another object type), or a start
    it does not model (lh06's bowl lies inside the open drawer: TAMP refused it in the session-1 eval)."""
    for spec in lh_pickplace_specs():
        st = spec.subtask
        if spec.task == "lh06_open_drawer_retrieve" and st.obj == "akita_black_bowl_1":
            continue
        obj_known = any(st.obj.startswith(o) for o in TAMP_OBJECTS)
        target_known = st.target is not None and any(st.target.startswith(o) for o in TAMP_OBJECTS) \
            or (st.target or "").endswith(("cook_region", "top_side"))
        assert not (obj_known and target_known and st.skill == "pick_place_on"), spec.key


def test_drawer_placements_start_with_the_drawer_open_past_libero_open() -> None:
    drawer = [s for s in lh_pickplace_specs() if s.subtask.target == "wooden_cabinet_1_top_region"
              and s.task != "lh06_open_drawer_retrieve"]  # lh06 starts with it open already
    assert drawer
    for s in drawer:
        assert s.set_joints and all(hi < -0.14 for _, _, hi in s.set_joints)  # WoodenCabinet Open: < -0.14


def test_wording_tells_the_cabinet_lid_from_its_top_drawer() -> None:
    # Both targets ground to the same perceived body (wooden_cabinet_1): only the words differ.
    lid = instructions_for(Subtask("pick_place_on", "cookies_1", "wooden_cabinet_1_top_side"))
    drawer = instructions_for(Subtask("pick_place_in", "cookies_1", "wooden_cabinet_1_top_region"))
    assert lid[0] == "put the cookies on the top of the cabinet"
    assert drawer[0] == "put the cookies in the top drawer"
    assert not set(lid) & set(drawer)


def test_lh_objects_are_worded_as_the_agent_names_them() -> None:
    assert instructions_for(Subtask("pick_place_on", "butter_1", "chefmate_8_frypan_1"))[0] == \
        "put the butter on the frying pan"
    assert instructions_for(Subtask("pick_place_on", "glazed_rim_porcelain_ramekin_1",
                                    "flat_stove_1_cook_region"))[0] == "put the ramekin on the stove"
    assert instructions_for(Subtask("pick_place_in", "butter_1", "wooden_tray_1_contain_region"))[0] == \
        "put the butter in the tray"


def test_the_memory_seed_plan_holds_lh_subtasks_bc_pickplace_was_trained_on() -> None:
    from lab.seed import SEED_PLAN

    trained = {(str(s.task), s.subtask.skill, s.subtask.obj, s.subtask.target) for s in lh_pickplace_specs()}
    lh_items = [i for i in SEED_PLAN if i.suite == LH_SUITE and i.skill in PICK_PLACE_SKILLS]
    assert lh_items
    for item in lh_items:
        assert (item.task, item.skill, item.obj, item.target) in trained, item
        assert item.policies == ("bc_pickplace",)  # TAMP refuses these objects; bc_articulated has no data
