"""Each LIBERO-Plus perturbation category verifiably changes what the session renders or returns,
severity 0 changes nothing, and removing a perturbation restores the scene bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from sim.human_paraphrases import of_instruction
from sim.paraphrase import paraphrase
from sim.session import LiberoSession, create_session
from sim.suites import get_task
from sim.types import PERTURBATION_CATEGORIES, Perturbation

pytestmark = pytest.mark.sim
SIZE = 64
CAMS = ("agentview", "wrist")


@pytest.fixture(scope="module")
def session():
    # one bowl starts in the top drawer, another on the cabinet: placed relative to fixtures
    s = create_session(get_task("libero_spatial", 4), seed=0)
    yield s
    s.close()


def _observe(s: LiberoSession, perturbation: Perturbation | None, seed: int = 0):
    s.set_perturbation(perturbation)
    s.reset(seed=seed)
    return s.observe(cameras=CAMS, size=SIZE)


@pytest.fixture(scope="module")
def baseline(session):
    return _observe(session, None)


def _positions(obs, names=None):
    return np.stack([obs.perception[n].position for n in (names or sorted(obs.perception))])


def _movable(s: LiberoSession):
    return sorted(s.ground_truth()["env"].objects_dict)


def test_same_seed_gives_the_same_poses_after_other_seeds_also_on_fixtures(session):
    first = _observe(session, None, seed=5)
    _observe(session, None, seed=6)
    again = _observe(session, None, seed=5)
    np.testing.assert_array_equal(_positions(first), _positions(again))
    drawer_bowl = session.evaluate(["(In akita_black_bowl_1 wooden_cabinet_1_top_region)"])[0]
    assert drawer_bowl.satisfied


def test_robot_init_perturbs_the_initial_joints(session, baseline):
    obs = _observe(session, Perturbation("robot_init", 0.8))
    delta = np.abs(obs.robot_state[:7] - baseline.robot_state[:7])
    assert delta.max() > 0.02
    assert not np.array_equal(obs.images["agentview"], baseline.images["agentview"])


def test_language_paraphrases_the_instruction_deterministically(session, baseline):
    session.set_perturbation(Perturbation("language", 0.9))
    session.reset(seed=0)
    first = session.instruction
    assert first != session.task.instruction
    session.reset(seed=0)
    assert session.instruction == first
    # one of the hand-written test paraphrases of the task's instruction
    assert first in {p.text for p in of_instruction(session.task.instruction, "test")}
    # the scene itself is untouched
    obs = session.reset(seed=0)
    np.testing.assert_array_equal(_positions(obs), _positions(baseline))


def test_layout_moves_the_movable_objects_only(session, baseline):
    obs = _observe(session, Perturbation("layout", 1.0))
    movable = _movable(session)
    shift = np.linalg.norm(_positions(obs, movable)[:, :2] - _positions(baseline, movable)[:, :2], axis=1)
    assert shift.max() > 0.01
    fixtures = sorted(set(obs.perception) - set(movable))
    np.testing.assert_allclose(_positions(obs, fixtures), _positions(baseline, fixtures), atol=1e-9)


@pytest.mark.parametrize("category", ["background", "lighting", "camera"])
def test_scene_appearance_categories_change_the_agentview_image_not_the_state(session, baseline, category):
    obs = _observe(session, Perturbation(category, 1.0))
    diff = np.abs(obs.images["agentview"].astype(int) - baseline.images["agentview"].astype(int))
    assert diff.mean() > 2.0, f"{category} changed the image too little"
    np.testing.assert_array_equal(_positions(obs), _positions(baseline))
    np.testing.assert_array_equal(obs.robot_state, baseline.robot_state)


def test_sensor_noise_corrupts_images_and_pose_estimates(session, baseline):
    obs = _observe(session, Perturbation("sensor_noise", 1.0))
    truth = session.ground_truth()["object_poses"]
    errors = [np.linalg.norm(obs.perception[n].position - truth[n].position) for n in obs.perception]
    assert 0.005 < float(np.mean(errors)) < 0.1
    for p in obs.perception.values():
        assert np.linalg.norm(p.quaternion) == pytest.approx(1.0)
    assert any(abs(obs.articulation[j] - session.ground_truth()["joint_qpos"][j]) > 0 for j in obs.articulation)
    for cam in CAMS:
        assert not np.array_equal(obs.images[cam], baseline.images[cam])
    np.testing.assert_array_equal(session.ground_truth()["robot_state"], baseline.robot_state)


@pytest.mark.parametrize("category", PERTURBATION_CATEGORIES)
def test_severity_zero_changes_nothing(session, baseline, category):
    obs = _observe(session, Perturbation(category, 0.0))
    assert session.instruction == session.task.instruction
    np.testing.assert_array_equal(obs.robot_state, baseline.robot_state)
    np.testing.assert_array_equal(_positions(obs), _positions(baseline))
    for cam in CAMS:
        np.testing.assert_array_equal(obs.images[cam], baseline.images[cam])


def test_perturbed_episodes_repeat_with_the_seed_and_vary_across_seeds(session):
    a = _observe(session, Perturbation("lighting", 0.7), seed=3)
    b = _observe(session, Perturbation("lighting", 0.7), seed=3)
    c = _observe(session, Perturbation("lighting", 0.7), seed=4)
    np.testing.assert_array_equal(a.images["agentview"], b.images["agentview"])
    assert not np.array_equal(a.images["agentview"], c.images["agentview"])


def test_removing_a_perturbation_restores_the_scene_bit_for_bit(session, baseline):
    _observe(session, Perturbation("background", 1.0))
    _observe(session, Perturbation("camera", 1.0))
    obs = _observe(session, None)
    for cam in CAMS:
        np.testing.assert_array_equal(obs.images[cam], baseline.images[cam])


def test_paraphrase_rules():
    text = "open the top drawer of the cabinet and put the bowl inside"
    assert paraphrase(text, 0.0, 0) == text
    low, high = paraphrase(text, 0.2, 0), paraphrase(text, 1.0, 0)
    assert low != text and high != text
    assert paraphrase(text, 1.0, 0) == high
    assert "first" in high and "then" in high  # restructured at high severity
    assert "cabinet's top drawer" in high or "cupboard's top drawer" in high


def test_filming_under_sensor_noise_changes_nothing_the_episode_observes(session):
    from sim.recorded import RecordedSession

    noisy = Perturbation("sensor_noise", 1.0)
    action = np.array([0.3, 0.0, -0.2, 0.0, 0.0, 0.0, -1.0])

    def episode(filmed: bool):
        session.set_perturbation(noisy)
        session.reset(seed=3)
        run = RecordedSession(session, every=1, size=SIZE) if filmed else session
        seen = [run.step(action) for _ in range(3)]
        seen.append(run.observe(cameras=CAMS, size=SIZE))
        return seen, run

    plain, _ = episode(filmed=False)
    filmed, recorded = episode(filmed=True)
    assert len(recorded.recorder.frames) == 4  # the start and every step
    for a, b in zip(plain, filmed, strict=True):
        np.testing.assert_array_equal(_positions(a), _positions(b))
        assert a.articulation == b.articulation
    for cam in CAMS:  # the checks' noisy images too
        np.testing.assert_array_equal(plain[-1].images[cam], filmed[-1].images[cam])
    session.set_perturbation(None)
