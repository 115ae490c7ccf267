"""Episode recording without a simulator: states to .npz, frames to MP4 and GIF, bad frames refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.errors import InvalidInput, InvalidState
from sim.recording import EpisodeRecorder, load_states, read_video
from sim.types import ROBOT_STATE_DIM, Observation


def _obs(step: int, with_image: bool, size: int = 32) -> Observation:
    rng = np.random.default_rng(step)
    images = {"agentview": rng.integers(0, 255, size=(size, size, 3), dtype=np.uint8)} if with_image else {}
    return Observation(step=step, robot_state=np.full(ROBOT_STATE_DIM, float(step)), perception={}, images=images)


@pytest.mark.parametrize("video", ["mp4", "gif"])
def test_states_and_frames_round_trip(tmp_path, video):
    rec = EpisodeRecorder(fps=10)
    for k in range(6):
        rec.record(_obs(k, with_image=k % 2 == 0), action=np.full(7, 0.1 * k))
    paths = rec.save(tmp_path, video=video)
    data = load_states(paths["states"])
    assert data["states"].shape == (6, ROBOT_STATE_DIM)
    np.testing.assert_array_equal(data["states"][:, 0], np.arange(6))
    np.testing.assert_array_equal(data["frame_steps"], [0, 2, 4])
    np.testing.assert_allclose(data["actions"][3], 0.3)
    frames = read_video(paths["video"])
    assert len(frames) == 3 and frames[0].shape[:2] == (32, 32)
    meta = json.loads((tmp_path / "episode.json").read_text())
    assert meta["n_steps"] == 6 and meta["n_frames"] == 3


def test_no_frames_means_no_video_and_states_still_saved(tmp_path):
    rec = EpisodeRecorder()
    rec.record(_obs(0, with_image=False))
    paths = rec.save(tmp_path)
    assert "video" not in paths and (tmp_path / "states.npz").exists()
    with pytest.raises(InvalidState):
        rec.save_video(tmp_path / "x.mp4")


def test_bad_frames_and_paths_are_refused(tmp_path):
    rec = EpisodeRecorder()
    with pytest.raises(InvalidInput):
        rec.add_frame(np.zeros((8, 8), dtype=np.uint8), 0)
    rec.add_frame(np.zeros((8, 8, 3), dtype=np.uint8), 0)
    with pytest.raises(InvalidInput):
        rec.add_frame(np.zeros((16, 16, 3), dtype=np.uint8), 1)
    with pytest.raises(InvalidInput) as exc:
        rec.save_video(tmp_path / "episode.avi")
    assert exc.value.field == "path"


def test_a_filmed_session_writes_what_runs_on_its_256_pixel_frames(tmp_path):
    from sim.fake import FakeSession, get_task
    from sim.recorded import FILM_SIZE, RecordedSession, caption

    plain = FakeSession(get_task("put_the_cube_on_the_plate"), seed=0)
    filmed = RecordedSession(FakeSession(get_task("put_the_cube_on_the_plate"), seed=0), every=1)
    caption(plain, "ignored")  # a session that is not filmed is left alone
    caption(filmed, "subtask: put the cube on the plate", "policy: tamp")
    filmed.step(np.zeros(7))
    first, captioned_frame = filmed.recorder.frames
    assert first.shape == (FILM_SIZE, FILM_SIZE, 3) == captioned_frame.shape
    band = slice(FILM_SIZE - 30, FILM_SIZE)
    assert captioned_frame[band].mean() < first[band].mean()  # the caption's dark band, from then on
    files = filmed.save(tmp_path)
    assert len(read_video(files["video"])) == 2


def test_a_film_frame_is_counted_as_film_and_the_steps_between_are_not():
    from core import phases
    from sim.fake import FakeSession, get_task
    from sim.recorded import RecordedSession

    was = phases.enabled()
    phases.reset()
    phases.enable()
    try:
        filmed = RecordedSession(FakeSession(get_task("put_the_cube_on_the_plate"), seed=0), every=2)
        for _ in range(4):
            filmed.step(np.zeros(7))
        counted = phases.totals()
    finally:
        phases.reset()
        if not was:
            phases.disable()
    assert counted["film"][1] == 3  # the first frame, then steps 2 and 4
    assert len(filmed.recorder.frames) == 3


def test_a_film_frame_draws_no_perception_noise_from_the_episode():
    from sim.fake import FakeSession, get_task
    from sim.recorded import RecordedSession
    from sim.types import Perturbation

    noisy = Perturbation("sensor_noise", 1.0)
    plain = FakeSession(get_task("put_the_cube_on_the_plate"), seed=3, perturbation=noisy)
    filmed = RecordedSession(FakeSession(get_task("put_the_cube_on_the_plate"), seed=3, perturbation=noisy), every=1)
    for _ in range(4):
        a, b = plain.step(np.zeros(7)), filmed.step(np.zeros(7))
        np.testing.assert_array_equal(a.perception["cube_1"].position, b.perception["cube_1"].position)
    assert len(filmed.recorder.frames) == 5
