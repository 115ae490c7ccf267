"""Laying a tall object along a cradle (the wine rack's tilted shelf): the region model, the plan
(``lay-on`` only for elongated objects), the hand's roll, and a real rollout in the libero_goal scene
with the bottle's type derived from its perceived shape, as domain extension derives it."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from core.errors import InvalidInput, OutOfCompetence
from policies.runner import run_policy
from policies.tamp import TampPolicy
from policies.tamp.knowledge import (
    OBJECTS_FILE,
    ObjectTable,
    default_object_table,
    load_object_table,
    shipped_with,
)
from policies.tamp.lay import bay_positions, lay_geometry
from policies.tamp.problem import build_scene
from sim.port import SimSession
from sim.subtasks import Subtask
from tests.policies.test_tamp_planning import kitchen, observe, steps
from tools.evolution.trigger import type_from_shape

WINE_ON_RACK = Subtask("pick_place_on", "wine_bottle_1", "wine_rack_1_top_region", "put the wine bottle on the rack")
# The bottle's perceived box in LIBERO (sim/perception.py: corners relative to its origin, at its base).
BOTTLE_BOX = np.array([[-0.0207, -0.022, 0.0011], [0.0219, 0.0222, 0.158]])


def with_bottle(box: np.ndarray = BOTTLE_BOX) -> ObjectTable:
    spec = type_from_shape("wine_bottle", box, "wine_bottle_1")
    spec.pop("learned_from")
    return shipped_with({"objects": {"wine_bottle": spec}})


def test_a_bottle_is_laid_in_the_rack_and_a_bowl_is_not() -> None:
    table = with_bottle()
    assert table.objects["wine_bottle"].layable and not table.objects["akita_black_bowl"].layable
    plan = [str(s) for s in TampPolicy(table=table).plan_for(WINE_ON_RACK, observe(kitchen())).plan]
    assert plan[-1] == "(lay-on wine_bottle_1 wine_rack_1_top_region)" and plan[0].startswith("(pick wine_bottle_1")
    with pytest.raises(OutOfCompetence) as err:
        steps(Subtask("pick_place_on", "akita_black_bowl_1", "wine_rack_1_top_region"), observe(kitchen()))
    assert err.value.details["reason"] == "no_plan"
    assert "lay-on needs (elongated akita_black_bowl_1)" in err.value.message


def test_the_roll_takes_world_up_onto_the_racks_slope() -> None:
    scene = build_scene(kitchen(), {}, None, default_object_table())
    ref = scene.regions["wine_rack_1_top_region"]
    axis, roll = lay_geometry(ref)
    # The rack is perceived turned by pi: its shelves rise toward world -y.
    assert np.allclose(axis, [0.0, -0.777, 0.629], atol=2e-3)
    assert np.allclose(roll.apply([0.0, 0.0, 1.0]), axis, atol=1e-6)
    assert np.degrees(roll.magnitude()) == pytest.approx(51.0, abs=0.5)
    assert np.allclose(roll.as_rotvec() / roll.magnitude(), [1.0, 0.0, 0.0], atol=1e-6)  # about world x
    bays = bay_positions(ref)
    assert [round(float(b[0] - ref.centre[0]), 3) for b in bays] == [0.06, -0.07]  # either side of the post


def test_a_cradle_without_its_axis_is_a_clear_error(tmp_path) -> None:
    raw = yaml.safe_load(OBJECTS_FILE.read_text())
    del raw["fixtures"]["wine_rack"]["regions"]["top_region"]["lay_axis"]
    bad = tmp_path / "objects.yaml"
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(InvalidInput) as err:
        load_object_table(bad)
    assert "fixtures.wine_rack.regions.top_region" in err.value.message and "lay_axis" in err.value.message


@pytest.mark.sim
def test_tamp_lays_the_wine_bottle_in_the_rack(fresh: SimSession) -> None:
    box = fresh.observe().perception["wine_bottle_1"].box
    policy = TampPolicy(table=with_bottle(np.asarray(box)))
    rollout = run_policy(fresh, policy, WINE_ON_RACK, max_steps=400, record=False, finish_steps=200)
    events = policy.report()["events"]
    assert rollout.success, (rollout.failure_reason, events)  # LIBERO's own On(wine_bottle_1, rack top_region)
    assert any(e.startswith("lay wine_bottle_1 in wine_rack_1_top_region") for e in events)
    assert rollout.steps < 400
