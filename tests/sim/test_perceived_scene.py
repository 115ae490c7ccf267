"""Noise-free perception read on demand (sim.perception.PerceivedScene) is the eager reading it replaced,
bit for bit, and still describes its own instant when read after the simulator moved on."""

from __future__ import annotations

import numpy as np
import pytest

from sim.perception import PerceivedScene, collision_geoms, upright_box
from sim.port import SimSession
from sim.types import Perturbation

pytestmark = pytest.mark.sim


def _eager(session: SimSession) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray | None]]:
    """Every object's pose and box, computed now from the simulator's frames (what observe() did)."""
    gt = session.ground_truth()
    model, data, offset = gt["model"], gt["data"], gt["frame_offset"]
    out = {}
    for name, pose in gt["object_poses"].items():
        body = model.body(gt["env"].get_object(name).root_body).id
        out[name] = (pose.position, pose.quaternion, upright_box(model, data, body, collision_geoms(model, body)))
    assert all(np.array_equal(out[n][0] - offset, data.xpos[model.body(gt["env"].get_object(n).root_body).id])
               for n in out)
    return out


def test_a_reading_equals_the_eager_one_and_keeps_its_instant(fresh: SimSession) -> None:
    for _ in range(3):
        fresh.step(np.array([0.6, 0.2, -0.3, 0, 0, 0, -1.0]))
    obs = fresh.observe()
    assert isinstance(obs.perception, PerceivedScene)
    expected = _eager(fresh)
    for _ in range(5):  # the arm moves on before anyone reads the first observation
        fresh.step(np.array([0.6, 0.2, -0.3, 0, 0, 0, 1.0]))
    assert set(obs.perception) == set(expected) and len(obs.perception) == len(expected)
    for name, (position, quaternion, box) in expected.items():
        pose = obs.perception[name]
        np.testing.assert_array_equal(pose.position, position)
        np.testing.assert_array_equal(pose.quaternion, quaternion)
        if box is None:
            assert pose.box is None
        else:
            np.testing.assert_array_equal(pose.box, box)
        assert obs.perception[name] is pose  # read once, kept: it reads like the dict it stands for
    assert dict(obs.perception) == {n: obs.perception[n] for n in expected}
    with pytest.raises(KeyError):
        obs.perception["no_such_object"]


def test_noisy_perception_is_drawn_for_every_object_at_once(fresh: SimSession) -> None:
    fresh.set_perturbation(Perturbation("sensor_noise", 0.5))
    try:
        fresh.reset(seed=0, init_state=0)
        a = fresh.observe().perception
        fresh.reset(seed=0, init_state=0)
        b = fresh.observe().perception
        assert isinstance(a, dict)  # the generator's draws keep their order, whoever reads what
        for name in a:
            np.testing.assert_array_equal(a[name].position, b[name].position)
    finally:
        fresh.set_perturbation(None)
        fresh.reset(seed=0, init_state=0)
