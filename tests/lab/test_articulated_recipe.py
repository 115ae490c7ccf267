"""bc_articulated's recipe: which articulated stages of the roboharness_lh classes it has demos of,
from which starts, and that demo specs keep their cache identity. Pure data; no simulator."""

from __future__ import annotations

import re

from lab.train.dataset import DemoSpec, prepare_start, spec_rng
from lab.train.recipes import LH, PARTLY_OPEN, PARTLY_OPEN_RANGE, RECIPES, lh_articulated_specs
from lab.train.trainers import DEMO_STARTS_KEY, demo_cache_path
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
    # Opening from closed starts from one drawer state; closing from a spread of open ones.
    goal = [s for s in RECIPES["bc_articulated"].specs if s.suite == "libero_goal" and not s.variant]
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



def _reopen_specs() -> list[DemoSpec]:
    return [s for s in RECIPES["bc_articulated"].specs if s.variant == PARTLY_OPEN]


def test_drawers_are_also_opened_from_part_way_open():
    # lh01 seed 0: the bowl placements pushed the opened top drawer back to -0.137 (Open is < -0.14) and
    # the clone, trained on opens from closed only, timed out re-opening it.
    reopen = _reopen_specs()
    where = {(s.suite, str(s.task), s.subtask.obj, s.arm_start is not None) for s in reopen}
    assert where >= {
        ("libero_goal", "put_the_bowl_on_the_plate", "wooden_cabinet_1_top_region", False),
        ("libero_goal", "put_the_bowl_on_the_plate", "wooden_cabinet_1_middle_region", False),
        (LH, "lh01_drawer_bowls", "wooden_cabinet_1_top_region", False),
        (LH, "lh01_drawer_bowls", "wooden_cabinet_1_top_region", True),  # hand where a handoff leaves it
    }
    for s in reopen:
        assert s.subtask.skill == "open" and s.n >= 10
        ((joint, lo, hi),) = s.set_joints
        level = s.subtask.obj.removeprefix("wooden_cabinet_1_").removesuffix("_region")
        assert joint == f"wooden_cabinet_1_{level}_level"
        assert -0.14 < lo < hi < 0.0  # not yet Open (< -0.14), not closed
        assert (lo, hi) == PARTLY_OPEN_RANGE
    # Each is its own data set beside the open from closed: its own key and cache entry.
    from_closed = {s.key for s in RECIPES["bc_articulated"].specs if s.subtask.skill == "open" and not s.variant}
    assert all(s.key.endswith("+" + PARTLY_OPEN) and s.key not in from_closed for s in reopen)


def test_a_variant_is_part_of_the_key_and_the_cache_digest():
    base = DemoSpec("libero_goal", "put_the_bowl_on_the_plate", Subtask("open", "wooden_cabinet_1_top_region"), 16)
    reopen = DemoSpec(base.suite, base.task, base.subtask, 16, variant=PARTLY_OPEN)
    assert "variant" not in repr(base) and f"variant={PARTLY_OPEN!r}" in repr(reopen)
    assert reopen.key == base.key + "+partly_open"
    assert demo_cache_path(reopen, 0, (0.0,)) != demo_cache_path(base, 0, (0.0,))


class _SlideScene:
    """A real MuJoCo model with one slide joint named like the cabinet's top drawer: the session
    surface that ``set_joints`` uses (ground truth, step)."""

    XML = """<mujoco><worldbody><body name="drawer"><joint name="wooden_cabinet_1_top_level" type="slide"
             axis="1 0 0" range="-0.16 0.01" limited="true"/><geom type="box" size=".1 .1 .02" mass="1"
             contype="0" conaffinity="0"/></body></worldbody><option gravity="0 0 0"/></mujoco>"""

    def __init__(self) -> None:
        import mujoco

        self.mujoco = mujoco
        self.model = mujoco.MjModel.from_xml_string(self.XML)
        self.data = mujoco.MjData(self.model)

    def ground_truth(self) -> dict:
        sim = type("Sim", (), {"forward": lambda _: self.mujoco.mj_forward(self.model, self.data)})()
        return {"model": self.model, "data": self.data, "sim": sim}

    def step(self, action) -> None:  # type: ignore[no-untyped-def]
        self.mujoco.mj_step(self.model, self.data)

    def joint(self) -> float:
        return float(self.data.qpos[self.model.joint("wooden_cabinet_1_top_level").qposadr[0]])


def test_a_partly_open_start_puts_the_drawer_in_its_range():
    spec = next(s for s in _reopen_specs() if s.task == "lh01_drawer_bowls" and s.arm_start is None)
    lo, hi = PARTLY_OPEN_RANGE
    rng = spec_rng(0, spec.key)
    values = []
    for _ in range(20):
        scene = _SlideScene()
        prepare_start(scene, spec, rng)  # no arm start: only the joint is set (then 3 held steps)
        values.append(scene.joint())
    assert all(lo <= v <= hi for v in values), values
    assert max(values) - min(values) > 0.3 * (hi - lo)  # spread over the range, not one value


def test_a_revised_motion_gives_its_skill_new_demo_cache_entries(monkeypatch):
    # Demos cached from the expert's old drawer close (straight in, pushing on to the step cap, then a
    # lift) must not be reused once the motion changed; other skills keep their entries.
    import hashlib

    from lab.expert import expert

    close = DemoSpec("libero_goal", "put_the_bowl_on_the_plate", Subtask("close", "wooden_cabinet_1_top_region"), 32)
    turn_on = DemoSpec("libero_goal", "put_the_bowl_on_the_plate", Subtask("turn_on", "flat_stove_1"), 15)
    revised = demo_cache_path(close, 0, (0.0,))
    kept = demo_cache_path(turn_on, 0, (0.0,))
    monkeypatch.setitem(expert.MOTION_REVISIONS, "close", 1)
    assert demo_cache_path(close, 0, (0.0,)) != revised
    assert demo_cache_path(turn_on, 0, (0.0,)) == kept
    # a skill at its first revision keeps the key it had before revisions existed
    monkeypatch.setitem(expert.MOTION_REVISIONS, "turn_on", 1)
    unchanged = hashlib.sha1((repr((turn_on, 0, (0.0,))) + DEMO_STARTS_KEY).encode()).hexdigest()[:12]
    assert demo_cache_path(turn_on, 0, (0.0,)).stem == unchanged
