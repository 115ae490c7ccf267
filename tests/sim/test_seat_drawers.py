"""Closed drawers of the roboharness_lh scenes are seated where they can be opened (sim/soft_reset.py)."""

from types import SimpleNamespace

import mujoco
import pytest

from sim.soft_reset import SEATED_DRAWER_MAX_DEPTH, seat_closed_drawers

XML = """<mujoco><worldbody><body name="cab">
  <body name="top"><joint name="wooden_cabinet_1_top_level" type="slide" axis="1 0 0" range="-0.16 0.01"/>
    <geom type="box" size="0.05 0.05 0.02" mass="0.1"/></body>
  <body name="mid"><joint name="wooden_cabinet_1_middle_level" type="slide" axis="1 0 0" range="-0.16 0.01"/>
    <geom type="box" size="0.05 0.05 0.02" mass="0.1"/></body>
  <body name="door"><joint name="microwave_1_microjoint" type="hinge" axis="0 0 1"/>
    <geom type="box" size="0.05 0.05 0.02" mass="0.1"/></body>
</body></worldbody></mujoco>"""


def _env(top: float, middle: float, door: float) -> tuple[SimpleNamespace, mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    data.qpos[:] = (top, middle, door)
    sim = SimpleNamespace(model=SimpleNamespace(_model=model), data=SimpleNamespace(_data=data),
                          forward=lambda: mujoco.mj_forward(model, data))
    return SimpleNamespace(sim=sim), model, data


def test_a_drawer_sampled_deep_in_is_seated_and_others_are_left_alone():
    env, model, data = _env(0.0048, 0.0004, 0.0048)
    assert seat_closed_drawers(env) == ["wooden_cabinet_1_top_level"]
    assert data.qpos[0] == pytest.approx(SEATED_DRAWER_MAX_DEPTH)
    assert data.qpos[1] == pytest.approx(0.0004)  # already seated
    assert data.qpos[2] == pytest.approx(0.0048)  # not a drawer


def test_an_open_drawer_is_not_touched():
    env, _, data = _env(-0.15, -0.155, 0.0)
    assert seat_closed_drawers(env) == []
    assert tuple(data.qpos[:2]) == pytest.approx((-0.15, -0.155))
