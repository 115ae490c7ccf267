"""The roboharness_lh suite: ten BDDL task classes that LIBERO loads, randomises per seed, renders,
and checks with its own predicates.

Static checks (no env) run first. Env checks build LIBERO's env directly from each BDDL file, one at
a time, and close it. By default three classes are exercised (an open drawer with a bowl inside,
the multi-range side bowl, the swap regions); the ``slow`` sweep covers all ten and also proves each
goal reachable in physics: the objects are put where the goal says, the articulations set, and
LIBERO's predicates must then all hold (a goal nobody could satisfy would otherwise go unnoticed).
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sim.lh_suite import BDDL_DIR, LH_SUITE, lh_tasks, restore_fixture_frames
from sim.types import TaskSpec

PAPER_SENTENCES = (  # Appendix A.1 of the paper, verbatim
    "Open the top drawer of the cabinet, place the middle bowl inside it, and place the remaining bowls on the plate.",
    "Place the butter and chocolate pudding in the pan, turn on the stove, and finally place the pan on the stove.",
    "Stack the bowl on the cabinet onto the ramekin, place the bowl on the stove onto the plate, "
    "and place the cookies on the cabinet.",
    "Place both bowls on the microwave and close the microwave.",
    "Place the bowl in the top drawer, close the drawer, and place the ketchup on the plate.",
    "Place the ramekin on the stove, retrieve the Akita black bowl from the open top drawer of the wooden cabinet "
    "and place it on the plate, and place the cookies in the open drawer.",
    "Place the bowl on the stove, turn on the stove, place the cream cheese on the bowl, "
    "and place the wine on the rack.",
    "Collect the cookies, alphabet soup, cream cheese, and butter, and place them in the tray.",
    "Place the side bowl on the cabinet, the center bowl on the plate, and the ramekin on the stove.",
    "Switch the position of the left bowl and popcorn, and collect the other bowl on the cabinet.",
)

# What the sentences presuppose about the start, as LIBERO predicates that must hold after a reset.
START_FACTS: dict[str, tuple[str, ...]] = {
    "lh03_stack_ramekin": ("(On akita_black_bowl_1 wooden_cabinet_1_top_side)",
                           "(On akita_black_bowl_2 flat_stove_1_cook_region)"),
    "lh04_microwave_bowls": ("(Open microwave_1)",),
    "lh05_drawer_ketchup": ("(Open wooden_cabinet_1_top_region)",),
    "lh06_open_drawer_retrieve": ("(Open wooden_cabinet_1_top_region)",
                                  "(In akita_black_bowl_1 wooden_cabinet_1_top_region)"),
}
FAST_CLASSES = ("lh06_open_drawer_retrieve", "lh09_side_center_bowls", "lh10_swap_bowl_popcorn")
HOLD = np.array([0, 0, 0, 0, 0, 0, -1.0])  # OSC delta 0: the arm holds its pose, gripper open
# Panda reach from LIBERO's base at (-0.66, 0, 0.912), measured by driving the grip site (gripper
# vertical) 2 cm above objects: beyond about 0.755 m horizontally joint 4 hits its limit (arm
# straight). Every object region stays inside that, and not so close that the arm must fold.
BASE_XY = np.array([-0.66, 0.0])
REACH_MAX, REACH_MIN = 0.755, 0.30


# ----------------------------------------------------------------------------------------------
# static checks


def _parse(path: str) -> dict[str, Any]:
    from sim.libero_setup import ensure_libero

    ensure_libero()
    from libero.libero.envs.bddl_utils import robosuite_parse_problem

    with contextlib.redirect_stdout(io.StringIO()):
        return robosuite_parse_problem(path)


def _fmt(state: list[str]) -> str:
    from sim.goals import format_predicate

    return format_predicate(state)


def test_ten_classes_in_paper_order_with_verbatim_sentences() -> None:
    tasks = lh_tasks()
    assert [t.index for t in tasks] == list(range(10))
    assert [t.instruction for t in tasks] == list(PAPER_SENTENCES)
    assert all(t.suite == LH_SUITE for t in tasks)
    assert [t.name[:4] for t in tasks] == [f"lh{i:02d}" for i in range(1, 11)]
    assert len({t.name for t in tasks}) == 10
    for t in tasks:
        assert Path(t.bddl_path).is_absolute() and Path(t.bddl_path).is_file()
        assert t.notes, f"{t.name} has no notes"


def test_stages_are_exactly_the_bddl_goal_and_no_goal_is_an_init_fact() -> None:
    for t in lh_tasks():
        parsed = _parse(t.bddl_path)
        goal = [_fmt(s) for s in parsed["goal_state"]]
        staged = [p for stage in t.stages for p in stage]
        assert len(t.stages) >= 2, t.name
        assert sorted(staged) == sorted(goal), t.name
        init = {_fmt(s) for s in parsed["initial_state"]}
        assert not init & set(goal), f"{t.name}: a goal predicate is declared true at start"


def test_every_movable_object_is_sampled_from_a_region_with_extent() -> None:
    """At least 4 cm x 4 cm of possible origins per object on the table (≥ 50 configurations
    per class are then reachable many times over); objects placed on or in fixtures are sampled
    inside those sites by LIBERO; all of it within the Panda's comfortable reach."""
    for t in lh_tasks():
        parsed = _parse(t.bddl_path)
        regions = parsed["regions"]
        fixtures = {n for names in parsed["fixtures"].values() for n in names}
        objects = {n for names in parsed["objects"].values() for n in names}
        placed = set()
        for state in parsed["initial_state"]:
            if state[0] not in ("on", "in"):
                continue
            name, where = state[1], state[2]
            placed.add(name)
            if where.startswith("kitchen_table_"):
                for x0, y0, x1, y1 in regions[where]["ranges"]:
                    if name in objects:
                        assert min(x1 - x0, y1 - y0) >= 0.04 - 1e-9, (t.name, name)
                        corners = np.array([(x, y) for x in (x0, x1) for y in (y0, y1)]) - BASE_XY
                        reach = np.linalg.norm(corners, axis=1)
                        assert REACH_MIN <= reach.min() and reach.max() <= REACH_MAX, (t.name, name, reach)
            else:
                assert name in objects, (t.name, name)
        assert objects | fixtures - {"kitchen_table"} == placed, t.name


def test_bddl_files_ship_inside_the_sim_package() -> None:
    """pyproject's package data ('*.bddl') applies because setuptools (namespaces on, the default
    for pyproject configs) finds sim.bddl.roboharness_lh as a package."""
    from setuptools import find_namespace_packages

    root = Path(__file__).resolve().parents[2]
    assert BDDL_DIR.parent.parent == root / "sim"
    packages = find_namespace_packages(where=str(root), include=["sim*"])
    assert "sim.bddl.roboharness_lh" in packages
    assert sorted(p.name for p in BDDL_DIR.glob("*.bddl")) == sorted(f"{t.name}.bddl" for t in lh_tasks())


# ----------------------------------------------------------------------------------------------
# env helpers


def _make_env(path: str) -> Any:
    from sim.libero_setup import ensure_libero

    ensure_libero()
    from libero.libero.envs.env_wrapper import ControlEnv

    with contextlib.redirect_stdout(io.StringIO()):
        return ControlEnv(bddl_file_name=path, controller="OSC_POSE", use_camera_obs=False,
                          has_renderer=False, has_offscreen_renderer=False, camera_names=[],
                          hard_reset=False, ignore_done=True)


@contextlib.contextmanager
def _env(task: TaskSpec) -> Iterator[Any]:
    env = _make_env(task.bddl_path)
    try:
        yield env
    finally:
        env.close()


def _reset(env: Any, seed: int) -> dict[str, np.ndarray]:
    """Seeded soft reset; returns the sampled pose (position + quaternion) of every movable object."""
    restore_fixture_frames(env)
    env.seed(seed)
    env.reset()
    inner = env.env
    return {n: np.concatenate([inner.sim.data.body_xpos[inner.obj_body_id[n]],
                               inner.sim.data.body_xquat[inner.obj_body_id[n]]]).copy()
            for n in inner.objects_dict}


def _settle(env: Any, steps: int = 10) -> None:
    for _ in range(steps):
        env.step(HOLD)


def _holds(env: Any, predicate: str) -> bool:
    from sim.goals import check, parse_predicate

    return check(env.env, parse_predicate(predicate))


def _render(env: Any, size: int = 48) -> np.ndarray:
    import mujoco

    inner = env.env
    model, data = inner.sim.model._model, inner.sim.data._data
    renderer = mujoco.Renderer(model, size, size)
    try:
        renderer.update_scene(data, camera="agentview")
        return renderer.render().copy()
    finally:
        renderer.close()


def _check_class(task: TaskSpec, seeds: tuple[int, ...] = (0, 1, 2)) -> None:
    from sim.goals import goal_status

    with _env(task) as env:
        poses = [_reset(env, s) for s in seeds]
        again = _reset(env, seeds[0])
        for n in again:  # same seed, same placement, bit for bit
            assert np.array_equal(again[n], poses[0][n]), (task.name, n)
        keys = [tuple(np.round(np.concatenate([p[n][:2] for n in sorted(p)]), 4)) for p in poses]
        assert len(set(keys)) == len(seeds), f"{task.name}: seeds gave identical placements"

        _settle(env, 25)  # a bowl sampled in the drawer drops ~10 cm into it
        status = goal_status(env.env, task.stages)
        assert not status.success and status.progress == 0.0, (task.name, status.to_dict())
        assert not any(p.satisfied for p in status.predicates), (task.name, status.to_dict())
        for fact in START_FACTS.get(task.name, ()):
            assert _holds(env, fact), (task.name, fact)
        _check_referring_expressions(task.name, env)

        frame = _render(env)
        assert frame.shape == (48, 48, 3) and frame.dtype == np.uint8
        assert frame.std() > 5.0, f"{task.name}: rendered frame is flat"


def _xy(env: Any, name: str) -> np.ndarray:
    inner = env.env
    return inner.sim.data.body_xpos[inner.obj_body_id[name]][:2].copy()


def _check_referring_expressions(name: str, env: Any) -> None:
    """The spatial words of the sentence hold for this sample (LIBERO's left = -y)."""
    if name == "lh01_drawer_bowls":  # middle = akita_black_bowl_3, between left _2 and right _1
        ys = [_xy(env, f"akita_black_bowl_{i}")[1] for i in (2, 3, 1)]
        assert ys[0] + 0.12 < ys[1] < ys[2] - 0.12, ys
    elif name == "lh09_side_center_bowls":
        side, center = _xy(env, "akita_black_bowl_1"), _xy(env, "akita_black_bowl_2")
        assert np.linalg.norm(center - [-0.09, 0.0]) < 0.05
        assert abs(side[1]) > abs(center[1]) + 0.15
    elif name == "lh10_swap_bowl_popcorn":
        assert _xy(env, "akita_black_bowl_1")[1] + 0.2 < _xy(env, "akita_black_bowl_2")[1]


# ----------------------------------------------------------------------------------------------
# env tests


def _task(name: str) -> TaskSpec:
    return next(t for t in lh_tasks() if t.name == name)


@pytest.mark.sim
@pytest.mark.parametrize("name", FAST_CLASSES)
def test_class_loads_randomises_renders_and_starts_unsolved(name: str) -> None:
    _check_class(_task(name))


@pytest.mark.sim
def test_fifty_seeds_give_fifty_distinct_placements() -> None:
    task = _task("lh10_swap_bowl_popcorn")
    with _env(task) as env:
        keys = set()
        sides = []
        for seed in range(50):
            poses = _reset(env, seed)
            keys.add(tuple(np.round(np.concatenate([poses[n][:2] for n in sorted(poses)]), 3)))
            sides.append(poses["akita_black_bowl_1"][1])
    assert len(keys) == 50
    assert np.ptp(sides) > 0.04  # spread over the region, not a jitter


@pytest.mark.sim
def test_side_bowl_is_sampled_on_both_sides() -> None:
    task = _task("lh09_side_center_bowls")
    with _env(task) as env:
        ys = [_reset(env, seed)["akita_black_bowl_1"][1] for seed in range(12)]
    assert min(ys) < -0.15 and max(ys) > 0.15, ys


@pytest.mark.sim
@pytest.mark.slow
@pytest.mark.parametrize("name", [t.name for t in lh_tasks()])
def test_every_class_loads_starts_unsolved_and_its_goal_is_reachable(name: str) -> None:
    task = _task(name)
    _check_class(task)
    with _env(task) as env:
        _reset(env, 3)
        _settle(env)
        _stage_the_goal(env, task)
        for stage in task.stages:
            for predicate in stage:
                assert _holds(env, predicate), (name, predicate)


# ----------------------------------------------------------------------------------------------
# putting a goal state together by hand (privileged, test-only): teleport objects, set joints


def _aabb(inner: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    """World bounding box of a body's collision geoms (and its children's)."""
    model, data = inner.sim.model._model, inner.sim.data._data
    root = model.body(inner.get_object(name).root_body).id
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3)
    for g in range(model.ngeom):
        b = model.geom_bodyid[g]
        while b not in (0, root):
            b = model.body_parentid[b]
        if b != root or (model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0):
            continue
        centre, half = model.geom_aabb[g][:3], model.geom_aabb[g][3:]
        pts = data.geom_xpos[g] + (data.geom_xmat[g].reshape(3, 3) @ (centre + half * signs).T).T
        lo, hi = np.minimum(lo, pts.min(0)), np.maximum(hi, pts.max(0))
    return lo, hi


def _support_top(inner: Any, xy: np.ndarray, exclude: str) -> float:
    top = 0.90  # the kitchen table's surface
    for n in list(inner.objects_dict) + [f for f in inner.fixtures_dict if f != "kitchen_table"]:
        if n == exclude:
            continue
        lo, hi = _aabb(inner, n)
        if lo[0] - 0.02 <= xy[0] <= hi[0] + 0.02 and lo[1] - 0.02 <= xy[1] <= hi[1] + 0.02:
            top = max(top, hi[2])
    return top


def _teleport(inner: Any, name: str, pos: np.ndarray) -> None:
    obj = inner.get_object(name)
    qpos = inner.sim.data.get_joint_qpos(obj.joints[-1]).copy()
    qpos[:3] = pos
    inner.sim.data.set_joint_qpos(obj.joints[-1], qpos)
    inner.sim.data.set_joint_qvel(obj.joints[-1], np.zeros(6))


def _site_xy_and_half(inner: Any, site: str) -> tuple[np.ndarray, np.ndarray]:
    model = inner.sim.model._model
    sid = model.site(site).id
    half = np.abs(inner.sim.data.site_xmat[sid].reshape(3, 3) @ model.site_size[sid])
    return inner.sim.data.site_xpos[sid].copy(), half


def _lay_along_site_normal(inner: Any, name: str, site: str) -> None:
    """Put an object's origin at a site with its long (z) axis along the site's normal."""
    from robosuite.utils.transform_utils import convert_quat, mat2quat

    sid = inner.sim.model._model.site(site).id
    frame = inner.sim.data.site_xmat[sid].reshape(3, 3)
    z, x = frame[:, 2], frame[:, 0]
    rotation = np.stack([x, np.cross(z, x), z], axis=1)
    joint = inner.get_object(name).joints[-1]
    pose = np.concatenate([inner.sim.data.site_xpos[sid], convert_quat(mat2quat(rotation), to="wxyz")])
    inner.sim.data.set_joint_qpos(joint, pose)
    inner.sim.data.set_joint_qvel(joint, np.zeros(6))
    inner.sim.forward()


def _stage_the_goal(env: Any, task: TaskSpec) -> None:
    """Make the goal true by privileged edits, in the sentence's order, letting physics settle."""
    from sim.goals import parse_predicate

    inner = env.env
    goal = [parse_predicate(p) for stage in task.stages for p in stage]
    riders = {(s[1], s[2]) for s in goal if s[0] in ("on", "in")}  # (rider, support) pairs in the goal
    shared: dict[str, int] = {}
    for name, *args in goal:
        if name in ("open", "close", "turnon", "turnoff"):
            target = args[0]
            state = inner.object_states_dict[target]
            parent = inner.get_object(getattr(state, "parent_name", None) or target)
            key = {"open": "default_open_ranges", "close": "default_close_ranges",
                   "turnon": "default_turnon_ranges", "turnoff": "default_turnoff_ranges"}[name]
            bounds = parent.object_properties["articulation"][key]
            # a drawer pushed fully home (the range's closed end) stays shut; some values between
            # bounce back a few mm through the drawer-frame contacts
            value = float(max(bounds) if name == "close" else np.mean(bounds))
            inside = [r for r, s in riders if s == target and target in inner.object_sites_dict
                      and _holds(env, f"(In {r} {target})")]
            before = inner.sim.data.get_site_xpos(target).copy() if target in inner.object_sites_dict else None
            state.set_joint(value)
            inner.sim.forward()
            for r in inside:  # carry what is in a drawer along with it
                delta = inner.sim.data.get_site_xpos(target) - before
                _teleport(inner, r, inner.sim.data.body_xpos[inner.obj_body_id[r]] + delta)
            inner.sim.forward()
            _settle(env, 15)
            continue
        rider, support = args
        index = shared.get(support, 0)
        shared[support] = index + 1
        if support in inner.object_sites_dict:
            centre, half = _site_xy_and_half(inner, support)
            if name == "in" and support.startswith("wooden_cabinet"):
                if not inner.object_states_dict[support].is_open():  # open the drawer to fill it
                    inner.object_states_dict[support].set_joint(-0.15)
                    inner.sim.forward()
                    centre, half = _site_xy_and_half(inner, support)
        else:
            centre = inner.sim.data.body_xpos[inner.obj_body_id[support]].copy()
            half = np.array([0.05, 0.05, 0.0])
        axis = int(np.argmax(half[:2]))
        offsets = [0.0]  # several riders on one table region (the plate area) stack
        if support == "chefmate_8_frypan_1":  # two items side by side within 3 cm of the centre
            axis, offsets = 1, [-0.022, 0.022]
        xy = centre[:2].copy()
        if sum(1 for s in goal if len(s) == 3 and s[2] == support) > 1:
            xy[axis] += offsets[index % len(offsets)]
        if support.endswith("contain_region"):  # four items in the tray: a 2 x 2 grid
            xy += np.array([(-0.065, -0.035), (0.065, -0.035), (-0.065, 0.035), (0.065, 0.035)][index % 4])
        if support == "wine_rack_1_top_region":  # a bottle lies along the slot's normal
            _lay_along_site_normal(inner, rider, support)
            _settle(env, 25)
            continue
        lo, _ = _aabb(inner, rider)
        origin_above_bottom = inner.sim.data.body_xpos[inner.obj_body_id[rider]][2] - lo[2]
        if name == "in" and support.startswith("wooden_cabinet"):
            z = centre[2] - half[2] + 0.005 + origin_above_bottom
        else:
            z = _support_top(inner, xy, exclude=rider) + 0.02 + origin_above_bottom
        carried = [r for r, s in riders if s == rider and _holds(env, f"(On {r} {rider})")]
        start = inner.sim.data.body_xpos[inner.obj_body_id[rider]].copy()
        _teleport(inner, rider, np.array([xy[0], xy[1], z]))
        for r in carried:  # what already sits on it (butter in the pan) moves with it
            _teleport(inner, r, inner.sim.data.body_xpos[inner.obj_body_id[r]] + np.array([xy[0], xy[1], z]) - start)
        inner.sim.forward()
        _settle(env, 25)
