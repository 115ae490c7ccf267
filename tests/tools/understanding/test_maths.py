from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput
from sim.types import ObjectPose
from tools.understanding.context import similarity_by_policy
from tools.understanding.pose import pose_statistics, stability_score
from tools.understanding.quality import assess, laplacian_variance, noise_sigma, to_grey


def _scene_image(seed: int = 0) -> np.ndarray:
    """A textured tabletop-like frame: gradients, edges and blocks."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(128), np.arange(128))
    g = 110 + 40 * np.sin(x / 6.0) * np.cos(y / 9.0) + 30 * (y / 128)
    for _ in range(6):
        r, c = rng.integers(10, 110, size=2)
        g[r:r + 15, c:c + 15] = rng.uniform(30, 220)
    return np.repeat(g.clip(0, 255)[..., None], 3, axis=2).astype(np.uint8)


def _blur(img: np.ndarray, k: int = 5) -> np.ndarray:
    f = img.astype(float)
    out = np.zeros_like(f)
    pad = np.pad(f, ((k, k), (k, k), (0, 0)), mode="edge")
    for dy in range(-k, k + 1):
        for dx in range(-k, k + 1):
            out += pad[k + dy:k + dy + f.shape[0], k + dx:k + dx + f.shape[1]]
    return (out / (2 * k + 1) ** 2).astype(np.uint8)


def test_black_image_is_underexposed_and_scores_low() -> None:
    raw, comp, score = assess(np.zeros((64, 64, 3), np.uint8))
    assert raw["under_exposed_fraction"] == 1.0 and raw["mean_grey"] == 0.0
    assert comp["exposure"] == 0.0 and score < 0.5
    _, _, good = assess(_scene_image())
    assert good > 0.8


def test_blur_lowers_sharpness_not_exposure() -> None:
    img = _scene_image()
    raw_s, comp_s, score_s = assess(img)
    raw_b, comp_b, score_b = assess(_blur(img))
    assert raw_b["laplacian_variance"] < 0.2 * raw_s["laplacian_variance"]
    assert comp_b["sharpness"] < comp_s["sharpness"] and score_b < score_s
    assert abs(raw_b["mean_grey"] - raw_s["mean_grey"]) < 3


def test_noise_estimate_tracks_added_noise_and_lowers_score() -> None:
    img = _scene_image()
    rng = np.random.default_rng(1)
    noisy = (img + rng.normal(0, 10, img.shape)).clip(0, 255).astype(np.uint8)
    assert noise_sigma(to_grey(img)) < 2.0
    assert 5.7 < noise_sigma(to_grey(noisy)) < 7.7  # per-channel σ 10 -> luma σ ≈ 6.7
    assert assess(noisy)[2] < assess(img)[2]
    # Noise inflates the Laplacian variance: sharpness alone would call the noisy frame better.
    assert laplacian_variance(to_grey(noisy)) > laplacian_variance(to_grey(img))


def test_overexposed_image_flagged() -> None:
    raw, comp, _ = assess(np.full((32, 32, 3), 250, np.uint8))
    assert raw["over_exposed_fraction"] == 1.0 and comp["exposure"] < 0.1


def test_bad_image_shape_is_rejected() -> None:
    with pytest.raises(InvalidInput):
        assess(np.zeros((4, 4, 4), np.uint8))


def _pose(name: str, p: np.ndarray) -> ObjectPose:
    return ObjectPose(name, p, np.array([0.0, 0.0, 0.0, 1.0]))


def test_static_vs_jittering_pose_stream() -> None:
    rng = np.random.default_rng(0)
    base = np.array([0.1, 0.2, 0.9])
    static = [{"bowl_1": _pose("bowl_1", base.copy())} for _ in range(10)]
    jitter = [{"bowl_1": _pose("bowl_1", base + rng.normal(0, 0.02, 3))} for _ in range(10)]
    s = pose_statistics(static)["bowl_1"]
    j = pose_statistics(jitter)["bowl_1"]
    assert s.position_std < 1e-12 and s.rotation_std == pytest.approx(0.0, abs=1e-6)
    assert 0.015 < j.position_std < 0.06
    assert np.allclose(s.mean_position, base)
    assert stability_score(s.position_std, 0.01) == pytest.approx(1.0) and stability_score(j.position_std, 0.01) < 0.3


def test_pose_drift_separates_motion_from_jitter() -> None:
    moving = [{"cup_1": _pose("cup_1", np.array([0.01 * i, 0.0, 0.9]))} for i in range(10)]
    assert pose_statistics(moving)["cup_1"].drift == pytest.approx(0.05, abs=1e-9)


def test_rotation_spread_from_quaternions() -> None:
    from scipy.spatial.transform import Rotation

    frames = [{"a_1": ObjectPose("a_1", np.zeros(3), Rotation.from_rotvec([0, 0, ang]).as_quat())}
              for ang in (-0.1, 0.1)]
    assert pose_statistics(frames)["a_1"].rotation_std == pytest.approx(0.1, abs=1e-6)


def test_empty_pose_window_is_an_error() -> None:
    with pytest.raises(InvalidInput, match="empty"):
        pose_statistics([])
    with pytest.raises(InvalidInput, match="no object"):
        pose_statistics([{}])


def test_similarity_by_policy_ranks_closest_reference_first() -> None:
    rng = np.random.default_rng(0)
    q = rng.normal(size=8)
    near = q + rng.normal(scale=0.1, size=(20, 8))
    far = rng.normal(size=(20, 8))
    out = similarity_by_policy(q, {"far": (far, [f"f{i}" for i in range(20)]),
                                   "near": (near, [f"n{i}" for i in range(20)])})
    assert out[0].policy == "near" and out[0].similarity > 0.9 > out[1].similarity
    assert out[0].nearest[0][0].startswith("n") and len(out[0].nearest) == 3
    with pytest.raises(InvalidInput):
        similarity_by_policy(q, {})


def test_auroc_of_separated_tied_and_reversed_scores() -> None:
    from lab.bench.understanding import auroc

    assert auroc([0.0, 0.1], [0.5, 0.6]) == 1.0
    assert auroc([0.5, 0.5], [0.5, 0.5]) == 0.5
    assert auroc([0.9], [0.1, 0.2]) == 0.0
