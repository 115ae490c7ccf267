"""Pose uncertainty: mean and variance of each object's estimated pose over a sliding window.

Input is a window of perception outputs (``Observation.perception`` dicts of ObjectPose, oldest
first). Positions are averaged directly; orientations by the sign-aligned quaternion mean, with the
spread reported as the RMS rotation angle (rad) of each estimate from that mean. An object's
position std is sqrt(trace of its position covariance) — one number in metres.

The window mixes two things a planner cares about: perception noise (jitter while the scene is
still) and real motion (an object sliding or being carried). ``drift`` — the distance between the
means of the window's first and second halves — separates them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from sim.types import ObjectPose


@dataclass(frozen=True)
class ObjectPoseStats:
    name: str
    n: int
    mean_position: NDArray[np.float64]  # (3,)
    position_variance: NDArray[np.float64]  # (3,) per-axis variance, m²
    position_std: float  # sqrt(trace(cov)), m
    mean_quaternion: NDArray[np.float64]  # (4,) x y z w
    rotation_std: float  # RMS angle from the mean orientation, rad
    drift: float  # |mean(second half) − mean(first half)|, m


def _quat_mean(q: NDArray[np.float64]) -> NDArray[np.float64]:
    q = q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-12)
    ref = q[0]
    aligned = np.where((q @ ref)[:, None] < 0, -q, q)
    m = aligned.mean(axis=0)
    unit: NDArray[np.float64] = m / max(float(np.linalg.norm(m)), 1e-12)
    return unit


def pose_statistics(window: Sequence[Mapping[str, ObjectPose]]) -> dict[str, ObjectPoseStats]:
    """Per-object statistics over a window of perception dicts. Objects seen in fewer than two
    estimates are still reported (variance 0, n = 1) so the caller sees they were barely observed."""
    if len(window) == 0:
        raise InvalidInput("the pose window is empty: pass at least two perception outputs", field="window")
    names = sorted({n for frame in window for n in frame})
    if not names:
        raise InvalidInput("no object poses in the window: perception returned nothing", field="window")
    out: dict[str, ObjectPoseStats] = {}
    for name in names:
        poses = [frame[name] for frame in window if name in frame]
        p = np.array([np.asarray(x.position, float) for x in poses])
        q = np.array([np.asarray(x.quaternion, float) for x in poses])
        var = p.var(axis=0)
        mq = _quat_mean(q)
        dots = np.clip(np.abs(q / np.linalg.norm(q, axis=1, keepdims=True) @ mq), 0.0, 1.0)
        angles = 2.0 * np.arccos(dots)
        half = len(p) // 2
        drift = float(np.linalg.norm(p[half:].mean(0) - p[:half].mean(0))) if half else 0.0
        out[name] = ObjectPoseStats(name, len(p), p.mean(axis=0), var, float(np.sqrt(var.sum())), mq,
                                    float(np.sqrt((angles ** 2).mean())), drift)
    return out


def stability_score(position_std: float, threshold: float) -> float:
    """1 for a perfectly still estimate, 0.5 at the threshold, → 0 as the jitter grows."""
    return float(1.0 / (1.0 + (position_std / threshold) ** 2))
