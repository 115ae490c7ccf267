"""Where the privileged expert sets a held object down in a region (a site: LIBERO's On / In read its box).

The candidates are points of the region's box (the held object's origin must end inside it); each is
scored by how much the held object, from resting at the region's floor up to 15 cm above, overlaps
with the scene's collision geometry (what already stands there: a second moka pot goes beside the
first; walls), then by how high the hand must let go to clear everything (a basket's walls are higher
than the hand can go between them). The least overlap wins, then the lowest release, then the centre.
A target that is an object (a plate, a bowl) is its centre: LIBERO's On wants the origins within 3 cm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.expert.grasps import box_overlap, hand_overlap, obstacles_around
from lab.expert.scene import SceneTruth

DESCENT = (0.0, 0.05, 0.10, 0.15)  # heights above the resting place at which the held object must be clear (m)
TURNS = (0.0, np.pi / 2, -np.pi / 2)  # hand turns tried on the way: a book stood into a narrow compartment
RELEASE = tuple(np.round(np.arange(0.0, 0.205, 0.01), 3))  # release heights tried, lowest first (m)


@dataclass(frozen=True)
class Placement:
    xy: np.ndarray  # where the held object's origin goes
    surface_z: float  # the surface it comes to rest on
    drop: float  # how far above resting the hand lets go
    clear_z: float  # the lowest grip height at which the held object passes over what stands around it
    turn: float = 0.0  # yaw (rad) to turn the hand by on the way, so that the object fits the region


def place_point(truth: SceneTruth, target: str, held: str, grip: np.ndarray, yaw: float, *,
                inside: bool, grid: int = 7) -> Placement:
    """Where and how to set the held object down. The release height is the lowest at which the hand
    clears everything: a tall-walled basket is filled by dropping from just above its walls, since the
    hand (21 cm along the finger axis) does not fit inside it."""
    if not truth.has_site(target):
        xy, z = truth.target_surface(target, inside=inside, held=held)
        return Placement(xy, z, 0.0, _clear_z(truth, held, grip, xy, z))
    pos, size, R = truth.site(target)
    start_z = pos[2] if inside else pos[2] + 0.25
    floor = truth.ray_down(np.array([pos[0], pos[1], start_z]), exclude_body=held)
    lo, hi = truth.object_box(held)
    origin = truth.body_pos(held)
    hand0 = np.asarray(grip, float) - origin  # the grip site relative to the object's origin
    obstacles = obstacles_around(truth, held, floor)
    room = np.maximum(np.abs(R @ size)[:2] - 0.01, 0.0)  # as LIBERO's in_box reads the box, with a margin

    def turned(turn: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The held object's box about its origin and the grip offset, the hand turned by ``turn``."""
        c, s_ = np.cos(turn), np.sin(turn)
        rz = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        pts = (corners - origin) @ rz.T
        return pts.min(axis=0), pts.max(axis=0), rz @ hand0

    def score(xy: np.ndarray, turn: float) -> tuple[float, float]:
        f_lo, f_hi, hand = turned(turn)

        def at(dz: float) -> np.ndarray:
            return np.array([xy[0], xy[1], floor - f_lo[2] + 0.01 + dz])

        body = sum(box_overlap(at(dz) + f_lo, at(dz) + f_hi, a, b) for dz in DESCENT for a, b in obstacles)
        drop = next((float(dz) for dz in RELEASE if hand_overlap(at(dz) + hand, yaw + turn, obstacles) <= 1e-9),
                    float(RELEASE[-1]))
        return round(body, 7), drop

    ticks = np.linspace(-1.0, 1.0, grid)
    cands = [pos[:2] + room * [u, v] for u in ticks for v in ticks]
    scored = []
    for t in TURNS:
        for i, c in enumerate(cands):
            body, drop = score(c, t)
            scored.append((body, abs(t), drop, float(np.linalg.norm(c - pos[:2])), i, t))
    body, _, drop, _, i, turn = min(scored)  # fit first, then no turn, the lowest release, the centre
    xy = cands[i].copy()
    z = truth.ray_down(np.array([xy[0], xy[1], start_z]), exclude_body=held)
    return Placement(xy, z, drop, _clear_z(truth, held, grip, xy, z), turn)


def _clear_z(truth: SceneTruth, held: str, grip: np.ndarray, xy: np.ndarray, floor: float,
             margin: float = 0.025) -> float:
    """The grip height at which the held object's bottom passes ``margin`` over everything standing
    within 6 cm of its footprint at ``xy`` (a basket's walls, a stove's other pot)."""
    lo, hi = truth.object_box(held)
    origin = truth.body_pos(held)
    below = float(grip[2] - lo[2])  # how far the held object hangs below the grip site
    f_lo, f_hi = np.asarray(xy) + (lo - origin)[:2] - 0.06, np.asarray(xy) + (hi - origin)[:2] + 0.06
    top = floor
    for o_lo, o_hi in obstacles_around(truth, held, floor):
        if np.all(o_hi[:2] > f_lo) and np.all(o_lo[:2] < f_hi):
            top = max(top, float(o_hi[2]))
    return top + below + margin
