"""Collision geometry of the TAMP grounding: the hand and arm as footprints, the scene as obstacles.

Everything here is computed from *perceived* poses and the object table's models, never from the
simulator. The arm is reduced to three parts, each a horizontal footprint with a bottom height
relative to the grip site, because what blocks a top-down grasp is a part of the arm coming down
onto something taller than the object (measured on LIBERO's Panda collision geoms):

- the **fingers**: a segment along the finger axis, ``finger_reach`` each side of the site (outer
  faces of the open fingers), reaching down to just below the site;
- the **palm**: a longer segment along the same axis, from ``palm_bottom`` above the site;
- the **wrist** (links 5-6): a capsule pointing from the site back toward the robot base, from
  ``wrist_bottom`` above the site. Near a cabinet it is the wrist, not the hand, that lands on the
  cabinet top: a top-down grasp of a bowl beside it stalls 3 cm above the rim.

Obstacles are columns (a disc or a yawed box in xy, with a top height): other objects, fixture
bodies (the cabinet carcass), and the four walls of an open drawer, so that a bowl *inside* a
drawer can be grasped between them and one beside it is not grasped with the wrist over them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from policies import primitives as P
from policies.safety import PANDA_JOINT_HI, PANDA_JOINT_LO, joint_motion, panda_jacobian
from policies.tamp.knowledge import HandModel


@dataclass(frozen=True)
class Obstacle:
    """Something the hand must not sweep into: a disc (``half_size`` None) or a yawed box in xy,
    reaching up to ``top`` (world z). ``label`` names it in the run's log."""

    centre: np.ndarray
    radius: float
    top: float
    half_size: tuple[float, float] | None = None
    yaw: float = 0.0
    label: str = ""

    def distance(self, p: np.ndarray) -> float:
        """Signed xy distance from ``p`` to the obstacle (negative inside)."""
        d = np.asarray(p, float)[:2] - np.asarray(self.centre, float)[:2]
        if self.half_size is None:
            return float(np.linalg.norm(d)) - self.radius
        c, s = np.cos(-self.yaw), np.sin(-self.yaw)
        local = np.abs(np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])) - np.asarray(self.half_size)
        outside = float(np.linalg.norm(np.maximum(local, 0.0)))
        return outside if outside > 0 else float(np.max(local))


def box_obstacle(centre: np.ndarray, yaw: float, offset: Sequence[float], half_size: Sequence[float],
                 top: float, label: str) -> Obstacle:
    """A box given in a fixture's frame (``offset`` from its perceived origin, rotated by its yaw)."""
    c, s = np.cos(yaw), np.sin(yaw)
    off = np.asarray(offset, float)
    world = np.asarray(centre, float)[:2] + np.array([c * off[0] - s * off[1], s * off[0] + c * off[1]])
    return Obstacle(np.array([world[0], world[1], 0.0]), 0.0, float(top),
                    (float(half_size[0]), float(half_size[1])), float(yaw), label)


def drawer_walls(centre: np.ndarray, yaw: float, half_size: Sequence[float], top: float,
                 thickness: float, front_depth: float, name: str) -> list[Obstacle]:
    """The four walls of an open drawer around its interior (region frame: the drawer opens toward
    local -y, where the front wall also carries the handle, ``front_depth`` deep)."""
    hx, hy = float(half_size[0]), float(half_size[1])
    t = thickness
    walls = [
        ((-(hx + t / 2), 0.0), (t / 2, hy + t)),
        ((hx + t / 2, 0.0), (t / 2, hy + t)),
        ((0.0, hy + t / 2), (hx + t, t / 2)),
        ((0.0, -(hy + front_depth / 2)), (hx + t, front_depth / 2)),
    ]
    return [box_obstacle(centre, yaw, off, hs, top, f"{name} wall") for off, hs in walls]


def _finger_axis(grasp: P.Pose) -> np.ndarray:
    axis = grasp.rotation.apply([1.0, 0.0, 0.0])[:2]  # fingers separate along the site x axis
    return axis / max(float(np.linalg.norm(axis)), 1e-9)


def _segment(c: np.ndarray, a: np.ndarray, lo: float, hi: float, n: int = 11) -> list[np.ndarray]:
    return [c + t * a for t in np.linspace(lo, hi, n)]


def arm_parts(grasp: P.Pose, hand: HandModel) -> list[tuple[str, list[np.ndarray], float, float]]:
    """(name, xy sample points, half width, bottom z) of each arm part at a grip-site pose."""
    c = np.asarray(grasp.pos, float)[:2]
    z = float(grasp.pos[2])
    axis = _finger_axis(grasp)
    back = np.asarray(hand.base_xy, float) - c
    back = back / max(float(np.linalg.norm(back)), 1e-9)
    return [
        ("fingers", _segment(c, axis, -hand.finger_reach, hand.finger_reach), hand.finger_half_width,
         z + hand.finger_bottom),
        ("palm", _segment(c, axis, -hand.half_span, hand.half_span), hand.half_width, z + hand.palm_bottom),
        ("wrist", _segment(c, back, -hand.wrist_front, hand.wrist_back, 7), hand.wrist_radius,
         z + hand.wrist_bottom),
    ]


def hand_clearance(grasp: P.Pose, obstacles: Iterable[Obstacle], hand: HandModel) -> float:
    """Smallest xy gap between any arm part and the obstacles that reach up to that part (lower
    ones pass under it). Negative: a collision."""
    return clearance_report(grasp, obstacles, hand)[0]


def clearance_report(grasp: P.Pose, obstacles: Iterable[Obstacle], hand: HandModel) -> tuple[float, str]:
    """The smallest gap and what it is between (``"wrist / wooden_cabinet_1 body"``), for the log."""
    gap, what = np.inf, "nothing near"
    obstacles = list(obstacles)
    for part, points, half_width, bottom in arm_parts(grasp, hand):
        for ob in obstacles:
            if ob.top <= bottom:
                continue
            d = min(ob.distance(q) for q in points) - half_width
            if d < gap:
                gap, what = d, f"{part} / {ob.label or 'object'}"
    return float(gap), what


def reachable(pos: np.ndarray, hand: HandModel, far: bool = False) -> bool:
    """Whether a top-down hand pose is inside the arm's comfortable reach, or (``far``) inside what
    it can still reach at all (FACTS: beyond x ~ 0.06 with the hand vertical, joint 4 hits its limit
    and the controller stalls)."""
    hi = hand.reach_x_far if far else hand.reach_x[1]
    return bool(hand.reach_x[0] <= pos[0] <= hi and abs(pos[1]) <= hand.reach_y)


def wrist_turn(joint_pos: np.ndarray, current: P.Pose, yaw: float, margin: float = 0.5,
               then: np.ndarray | None = None) -> float:
    """Of the two equivalent top-down yaws of a parallel gripper (``yaw`` and ``yaw`` + pi), the one
    the wrist can turn to without running joint 7 into its limit (from proprioception: the arm's
    Jacobian says which way joint 7 moves for a turn about world z). A grasp of a bowl at the
    robot's left asks joint 7 for 2.9 rad the short way round and the hand stalls 9 cm above the
    rim. Returns the yaw to command, as current yaw + signed turn (the turn may exceed pi/2).

    ``then``: a world rotation (rotation vector) the hand makes after the turn — laying a bottle rolls
    it 51 deg, which runs joint 7 a long way too — counted into the joint's predicted end value."""

    q = np.asarray(joint_pos, float)
    J = panda_jacobian(q)
    # Joint motion for a pure turn about world z (position held), damped least squares.
    twist = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    dq = joint_motion(J, twist)
    after = np.zeros(7) if then is None else joint_motion(J, np.concatenate([np.zeros(3), then]))
    now = float(np.arctan2(*(current.rotation.apply([1.0, 0.0, 0.0])[[1, 0]])))  # site x axis heading
    base = float(np.arctan2(np.sin(yaw + np.pi / 2 - now), np.cos(yaw + np.pi / 2 - now)))
    best_turn, best_key = base, None
    for turn in (base, base - np.pi, base + np.pi):  # the same grasp, or the other way round either way
        q_end = q + dq * turn + after
        room = float(np.min(np.minimum(q_end - PANDA_JOINT_LO, PANDA_JOINT_HI - q_end)[6:7]))
        key = (room >= margin, -abs(turn) if room >= margin else room)
        if best_key is None or key > best_key:
            best_turn, best_key = turn, key
    return now - np.pi / 2 + best_turn


WEDGE_MARGIN = 0.1  # rad: a joint this close to a stop makes the arm "wedged" for the homing below


def wedged_joints(joint_pos: np.ndarray, margin: float = WEDGE_MARGIN) -> list[int]:
    """The joints (1-based) within ``margin`` of a stop: another policy left the arm twisted there."""

    q = np.asarray(joint_pos, float)
    room = np.minimum(q - PANDA_JOINT_LO, PANDA_JOINT_HI - q)
    return [int(i) + 1 for i in np.flatnonzero(room < margin)]


def home_yaw(joint_pos: np.ndarray, current: P.Pose, probe: float = 0.3, margin: float = 0.05) -> float:
    """The top-down yaw to head home with from a wedged arm: of yaws every 15 deg, the one needing the
    least rotation whose first ``probe`` rad of it (Jacobian prediction) keeps every joint ``margin``
    from its stops; else the one that leaves the most room. Any top-down yaw is a fine home, but
    the shortest rotation to the default one may run a twisted wrist further into its stop (lh02:
    bc_articulated left joints 5 and 7 at their stops with the hand 128 deg from vertical, and every
    move toward the usual home was clipped to nothing for 400 steps)."""

    q = np.asarray(joint_pos, float)
    J = panda_jacobian(q)
    best: tuple[tuple[bool, float], float] | None = None
    for yaw in np.radians(np.arange(-180.0, 180.0, 15.0)):
        err = P.rotation_error(current.quat, P.top_down_quat(float(yaw)))
        size = float(np.linalg.norm(err))
        dq = joint_motion(J, np.concatenate([np.zeros(3), err]))
        q_next = q + dq * (probe / max(size, 1e-6))
        room = float(np.min(np.minimum(q_next - PANDA_JOINT_LO, PANDA_JOINT_HI - q_next)))
        key = (room >= margin, -size if room >= margin else room)
        if best is None or key > best[0]:
            best = (key, float(yaw))
    assert best is not None
    return best[1]
