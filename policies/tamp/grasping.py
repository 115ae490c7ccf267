"""Grasp and place poses of the TAMP executor: which grasp of an object's type to take, and where
the hand goes when the held object is set down (the place candidates, turned by the type's spins).

Poses are the grip site's, top-down, in world coordinates; the arm is the hand model's footprints
(geometry.py), checked for reach and clearance against the perceived obstacles at the pick and at
the place, so a grasp is chosen with its place in view.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from policies import primitives as P
from policies.tamp.geometry import Obstacle, hand_clearance, reachable
from policies.tamp.knowledge import GraspModel, HandModel, ObjectType
from policies.tamp.problem import yaw_of


def wrap_half_pi(a: float) -> float:
    """A parallel gripper is symmetric: yaw and yaw + pi are the same grasp; keep |yaw| <= pi/2."""
    return float((a + np.pi / 2) % np.pi - np.pi / 2)


def finger_heading(pose: P.Pose) -> float:
    """World heading of the grip site's x axis (the finger axis); yaw = heading - pi/2."""
    x = pose.rotation.apply([1.0, 0.0, 0.0])
    return float(np.arctan2(x[1], x[0]))


def grasp_of(otype: ObjectType) -> GraspModel:
    """The type's grasp. A type without one is a support that is never picked up: the problem gives it no
    ``graspable`` fact, so no plan picks it, and asking for its grasp is a bug of the caller."""
    if otype.grasp is None:
        raise ValueError(f"object type {otype.description!r} has no grasp: it is never picked up")
    return otype.grasp


def grasp_pose(otype: ObjectType, position: np.ndarray, quat_xyzw: np.ndarray, turn: float = 0.0) -> P.Pose:
    """The grip-site pose that grasps an object of this type at a perceived pose.

    ``turn`` rotates the whole grasp (offset and yaw) about the object's vertical axis: for round
    objects any turn is the same grasp of another part of the rim. A grasp aligned to the object
    (boxes) turns with the object's perceived yaw as well: its offset and yaw are in the object's frame.
    """
    g = grasp_of(otype)
    spin = turn + (yaw_of(quat_xyzw) if g.align_to_object else 0.0)
    yaw = g.yaw + spin
    c, s = np.cos(spin), np.sin(spin)
    off = np.asarray(g.offset, float)
    off = np.array([c * off[0] - s * off[1], s * off[0] + c * off[1], off[2]])
    return P.top_down_pose(np.asarray(position, float) + off, wrap_half_pi(yaw))


@dataclass(frozen=True)
class PlaceQuery:
    """Where a grasped object will be set down: candidate origin positions (xy, best first) at
    height ``z``, among ``obstacles``. The grasp must leave the hand free there too (fingers between
    a drawer's walls), so it is chosen with the place in view."""

    candidates: tuple[np.ndarray, ...]
    z: float
    obstacles: tuple[Obstacle, ...] = ()
    spins: tuple[float, ...] | None = None  # turns to try there (None: the type's own place spins)
    # what already stands inside a container and the held object's footprint: a candidate where the
    # object would come down on one of them ranks after every free one (four things into lh08's tray
    # were all released at its centre, each on the one before, the last resting above the tray)
    contents: tuple[Obstacle, ...] = ()
    held_radius: float = 0.0
    # where the origin goes for a given spin, instead of ``candidates`` (an object turned to fit a narrow
    # region is centred there by its box, which lies on one side of its origin or the other as it turns)
    at_spin: tuple[tuple[float, np.ndarray], ...] = ()

    def candidates_for(self, spin: float) -> tuple[np.ndarray, ...]:
        return next(((xy,) for t, xy in self.at_spin if t == spin), self.candidates)

    def room(self, xy: np.ndarray) -> float:
        """How far the held object at ``xy`` stays from the nearest content (capped at 0: free)."""
        return min(0.0, min((ob.distance(xy) for ob in self.contents), default=np.inf) - self.held_radius)

    def turns(self, otype: ObjectType) -> tuple[float, ...]:
        return self.spins if self.spins is not None else otype.place.spins


@dataclass(frozen=True)
class PlaceChoice:
    """The best place candidate for a grasp: the held object's origin (xy), its turn about the
    vertical (``spin``), the hand pose there, whether that is within reach and the arm's clearance."""

    reachable: bool
    clearance: float
    xy: np.ndarray
    spin: float
    hand: P.Pose


def spun(hand: P.Pose, obj: np.ndarray, spin: float) -> P.Pose:
    """The hand pose after turning the held object (origin ``obj``) by ``spin`` about the vertical."""
    turn = Rotation.from_euler("z", spin)
    return P.Pose(np.asarray(obj, float) + turn.apply(np.asarray(hand.pos, float) - np.asarray(obj, float)),
                  (turn * hand.rotation).as_quat())


def place_hand_gap(grasp: P.Pose, position: np.ndarray, query: PlaceQuery, hand: HandModel,
                   far: bool = False, spins: Sequence[float] = (0.0,)) -> PlaceChoice:
    """For a grasp of an object at ``position``: the best place candidate, keeping the hand's offset
    from the object's origin while carrying — turned by one of ``spins`` (the first reachable, clear
    one in order: no turn is preferred when it will do)."""
    grip_minus_obj = np.asarray(grasp.pos, float) - np.asarray(position, float)
    best: tuple[tuple[bool, float, float], PlaceChoice] | None = None
    for spin in spins:
        for xy in query.candidates_for(spin):
            obj = np.array([xy[0], xy[1], query.z])
            pose = spun(P.Pose(obj + grip_minus_obj, grasp.quat), obj, spin)
            score = (reachable(pose.pos, hand, far), query.room(xy), hand_clearance(pose, query.obstacles, hand))
            if best is None or score > best[0]:
                best = (score, PlaceChoice(score[0], score[2], np.asarray(xy, float), float(spin), pose))
        if best is not None and best[0][0] and best[0][1] == 0.0 and best[0][2] >= hand.min_gap:
            break
    assert best is not None
    return best[1]


def choose_grasp(otype: ObjectType, position: np.ndarray, quat_xyzw: np.ndarray,
                 obstacles: Sequence[Obstacle], hand: HandModel,
                 place: PlaceQuery | None = None) -> tuple[P.Pose, float]:
    """Pick among the type's grasp candidates (in its preference order) the first that is feasible:
    every arm part clears every perceived obstacle at the grasp and — when the destination is known
    — at the place, and both hand poses are within reach. Else the least bad candidate.
    Returns (pose, clearance)."""
    grasp = grasp_of(otype)
    turns = grasp.turns if grasp.turns else (0.0,)
    best: tuple[tuple[bool, float], P.Pose, float] | None = None
    for far in (False, True):  # within comfortable reach first; out to the far limit only if none fits
        for turn in turns:
            pose = grasp_pose(otype, position, quat_xyzw, turn)
            gap = hand_clearance(pose, obstacles, hand)
            reach = reachable(pose.pos, hand, far)
            if place is not None:
                there = place_hand_gap(pose, position, place, hand, far, place.turns(otype))
                reach = reach and there.reachable
                gap = min(gap, there.clearance)
            if reach and gap >= hand.min_gap:
                return pose, gap
            score = (reach, gap)  # among misses: the reachable one with the most room
            if best is None or score > best[0]:
                best = (score, pose, gap)
    assert best is not None
    return best[1], best[2]
