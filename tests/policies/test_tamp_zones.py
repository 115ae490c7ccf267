"""Named table zones from the scene's map as TAMP place targets (lh10: "the popcorn's initial
region"): planned onto when free, blocked while something stands in them, refused without a map."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import OutOfCompetence
from policies.tamp import TampPolicy
from policies.tamp.problem import table_zones
from sim.subtasks import Subtask
from sim.types import ROBOT_STATE_DIM, ObjectPose, Observation

IDENT = np.array([0.0, 0.0, 0.0, 1.0])
YAW_PI = np.array([0.0, 0.0, 1.0, 0.0])
# lh10 as the session's map gives it: table zones, and the cabinet's own (moving) regions
MAP = {"kitchen_table_left_bowl_init_region": [0.01, -0.17, 0.875],
       "kitchen_table_popcorn_init_region": [0.01, 0.03, 0.875],
       "kitchen_table_other_bowl_init_region": [-0.17, 0.17, 0.875],
       "wooden_cabinet_1_top_side": [-0.226, -0.26, 1.127]}
POPCORN = "kitchen_table_popcorn_init_region"


def _obs(**at: tuple[float, float, float]) -> Observation:
    where = {"akita_black_bowl_1": (0.012, -0.168, 0.898), "akita_black_bowl_2": (-0.17, 0.172, 0.898),
             "popcorn_1": (0.01, 0.03, 0.93)} | at
    perception = {n: ObjectPose(n, np.array(p), IDENT) for n, p in where.items()}
    perception["wooden_cabinet_1"] = ObjectPose("wooden_cabinet_1", np.array([-0.222, -0.244, 0.905]), YAW_PI)
    state = np.zeros(ROBOT_STATE_DIM)
    state[7:10] = [-0.208, 0.0, 1.173]
    state[14:16] = [0.039, -0.039]
    art = {f"wooden_cabinet_1_{lvl}_level": 0.0 for lvl in ("top", "middle", "bottom")}
    return Observation(step=0, robot_state=state, perception=perception, articulation=art)


def _policy() -> TampPolicy:
    p = TampPolicy()
    p.bind_scene_map(MAP)
    return p


def test_only_the_table_zones_of_the_map_are_taken() -> None:
    zones = table_zones(MAP, _obs().perception)
    assert set(zones) == {n for n in MAP if n.startswith("kitchen_table_")}


def test_a_bowl_goes_onto_a_free_table_zone() -> None:
    plan = _policy().plan_for(
        Subtask("pick_place_on", "akita_black_bowl_1", POPCORN), _obs(popcorn_1=(0.01, -0.1, 0.93))
    )
    assert [str(s) for s in plan.plan] == ["(pick akita_black_bowl_1 kitchen_table_left_bowl_init_region)",
                                           f"(place-on akita_black_bowl_1 {POPCORN})"]


def test_a_zone_something_unknown_stands_in_has_no_plan() -> None:
    """The popcorn (outside the object set) still occupies its zone: TAMP cannot clear it."""
    with pytest.raises(OutOfCompetence) as err:
        _policy().check(Subtask("pick_place_on", "akita_black_bowl_1", POPCORN), _obs())
    assert err.value.details["reason"] == "no_plan"
    assert POPCORN in err.value.message
    assert err.value.details["blocked_by"] == []  # nothing another policy could switch: an obstacle it cannot move


def test_without_a_scene_map_a_table_zone_is_an_unknown_target() -> None:
    with pytest.raises(OutOfCompetence) as err:
        TampPolicy().check(Subtask("pick_place_on", "akita_black_bowl_1", POPCORN), _obs(popcorn_1=(0.01, -0.1, 0.93)))
    assert err.value.details["reason"] == "unknown_target"
