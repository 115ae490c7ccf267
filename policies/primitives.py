"""Motion primitives: target poses in, OSC_POSE delta actions out.

Every primitive is a generator that *yields* 7-d actions (sim.port) and reads the robot's current
state from a shared :class:`MotionContext` whose ``obs`` the caller refreshes before each resume.
Primitives compose with ``yield from`` and return a bool (reached or not). They read only what
they are given — poses — so the TAMP planner can feed them *perceived* poses and the privileged
expert *true* ones. :class:`MotionExecutor` turns a motion into a policy's ``act(obs)``.

Frames (FACTS.md, "Controlling a Panda in LIBERO"): the controlled point is the grip site, whose frame
the robot state's quaternion (x y z w) is. Top-down: site x along world +y, site z down; fingers
separate along site x. The controller's rotation delta is a world-frame axis-angle.

    ctx = MotionContext(obs)
    executor = MotionExecutor(ctx, pick_and_place(ctx, grasp=top_down_pose(rim_point, yaw), place_at=...))
    action = executor.act(obs)    # None when the motion is finished
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from sim.types import ROBOT_STATE_LAYOUT, Observation

POS_SCALE = 0.05  # metres per action unit (OSC_POSE default output range)
ROT_SCALE = 0.5  # radians per action unit
GRIPPER_OPEN = -1.0
GRIPPER_CLOSE = 1.0
GRIPPER_SETTLE_STEPS = 12  # 10-12 steps to open or close fully
FINGER_OPEN = 0.04  # finger qpos when fully open (per finger)
HAND_OPEN = 0.07  # finger opening (m) above which the hand counts as open

Motion = Generator[np.ndarray, None, bool]

# Top-down grasp frame (columns: site x, y, z in world): x -> +y, y -> +x, z -> -z.
_TOP_DOWN = Rotation.from_matrix(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))


@dataclass(frozen=True)
class Pose:
    """A grip-site pose in the world frame: position (m) and quaternion (x y z w)."""

    pos: np.ndarray
    quat: np.ndarray

    @property
    def rotation(self) -> Rotation:
        return Rotation.from_quat(self.quat)

    def moved(self, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> Pose:
        return Pose(np.asarray(self.pos, float) + np.array([dx, dy, dz]), self.quat)

    def at(self, pos: Sequence[float] | np.ndarray) -> Pose:
        return Pose(np.asarray(pos, float).copy(), self.quat)

    def with_z(self, z: float) -> Pose:
        p = np.asarray(self.pos, float).copy()
        p[2] = z
        return Pose(p, self.quat)


def top_down_quat(yaw: float = 0.0) -> np.ndarray:
    """Gripper pointing down, rotated by ``yaw`` (rad) about world z from fingers-along-world-y."""
    return (Rotation.from_euler("z", yaw) * _TOP_DOWN).as_quat()


def horizontal_quat(approach_yaw: float = -np.pi / 2, *, fingers_level: bool = False) -> np.ndarray:
    """Gripper pointing horizontally, fingers separating vertically (for a horizontal bar handle).

    ``approach_yaw`` is the world-z heading the site z axis points along: -pi/2 approaches along
    world -y (LIBERO's wooden cabinet faces +y), 0 along +x. Built as the top-down frame turned
    -90 degrees about world x, then yawed; the 180-degree-opposite choice makes the arm wander.
    ``fingers_level`` turns the hand a quarter about its pointing axis so the fingers separate
    horizontally: the hand is then only its thickness tall (about 7 cm instead of about 20), which
    is what lets it push a front a few centimetres above the table.
    """
    base = Rotation.from_euler("x", -np.pi / 2) * _TOP_DOWN  # site z -> world -y
    if fingers_level:
        base = base * Rotation.from_euler("z", np.pi / 2)  # about the site's own z, the pointing axis
    return (Rotation.from_euler("z", approach_yaw + np.pi / 2) * base).as_quat()


def handle_quat(heading: float) -> np.ndarray:
    """The hand for a drawer's handle bar, pointing along ``heading``: of the two frames a half turn
    apart about the pointing axis (the gripper is symmetric under it), the one nearer LIBERO's
    default hand, so the wrist's last joint stays inside its range. Reaching into a cabinet that opens
    toward -y, the other one ran that joint onto its limit 6 cm short of the handle (the white
    cabinet's top drawer in LIBERO-90 KITCHEN_SCENE4: 0 of 3 dev episodes opened, 2 of 3 with this);
    a cabinet that opens toward +y (libero_goal's) keeps the frame it always had."""
    frame = Rotation.from_quat(horizontal_quat(heading))
    turned = frame * Rotation.from_euler("z", np.pi)
    home = Rotation.from_quat(top_down_quat(0.0)).inv()
    near = (home * turned).magnitude() < (home * frame).magnitude() - 1e-6
    return (turned if near else frame).as_quat()


LOW_PUSH_PITCH = np.pi / 4  # rad below level: a push near the table (low_push_quat)


def low_push_quat(d: Sequence[float] | np.ndarray) -> np.ndarray:
    """The hand for pushing a front near the table along ``d``: fingers level, pitched 45 degrees down.

    Level fingers make the hand its thickness tall instead of its width (the lower half of an upright
    hand stands on the table above a handle 4.6 cm over it: the white cabinet's bottom drawer). The
    pitch lifts the wrist and forearm, which behind a level hand run at the table's height through
    whatever stands in front of the cabinet (a wine rack, in that scene: 0 of 25 closed level, pitched
    the dev episodes tried closed)."""
    d = np.asarray(d, float)
    level = Rotation.from_quat(horizontal_quat(float(np.arctan2(d[1], d[0])), fingers_level=True))
    down = np.cross(d, [0.0, 0.0, -1.0])
    return (Rotation.from_rotvec(down / np.linalg.norm(down) * LOW_PUSH_PITCH) * level).as_quat()


def top_down_pose(pos: Sequence[float] | np.ndarray, yaw: float = 0.0) -> Pose:
    return Pose(np.asarray(pos, float).copy(), top_down_quat(yaw))


def eef_pose(robot_state: np.ndarray) -> Pose:
    a, b = ROBOT_STATE_LAYOUT["eef_pos"]
    c, d = ROBOT_STATE_LAYOUT["eef_quat"]
    return Pose(np.asarray(robot_state[a:b], float).copy(), np.asarray(robot_state[c:d], float).copy())


def finger_opening(robot_state: np.ndarray) -> float:
    """Distance between the two fingers (m): about 0.08 open, about 0.0 closed on nothing."""
    a, b = ROBOT_STATE_LAYOUT["gripper"]
    f = np.asarray(robot_state[a:b], float)
    return float(abs(f[0]) + abs(f[1]))


def rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """World-frame axis-angle taking ``current`` to ``target`` (R_target = R(err) * R_current)."""
    return (Rotation.from_quat(target) * Rotation.from_quat(current).inv()).as_rotvec()


@dataclass(frozen=True)
class Gains:
    """Proportional gains, in action units per metre / radian of error, and per-step caps."""

    pos: float = 1.0 / POS_SCALE  # action that puts the controller goal exactly at the target
    rot: float = 1.0 / ROT_SCALE
    max_pos: float = 1.0  # action units; 1.0 is about 1.3 cm/step in free space
    max_rot: float = 1.0


def pose_action(current: Pose, target: Pose, gripper: float, gains: Gains = Gains(), speed: float = 1.0) -> np.ndarray:
    """One OSC_POSE action steering ``current`` toward ``target`` (proportional, clipped)."""
    dp = (np.asarray(target.pos, float) - current.pos) * gains.pos
    cap = gains.max_pos * speed
    norm = float(np.linalg.norm(dp))
    if norm > cap:
        dp *= cap / norm
    dr = rotation_error(current.quat, target.quat) * gains.rot
    rnorm = float(np.linalg.norm(dr))
    if rnorm > gains.max_rot:
        dr *= gains.max_rot / rnorm
    return np.concatenate([dp, dr, [gripper]]).astype(np.float64)


@dataclass
class MotionContext:
    """The latest observation, shared by the primitives of one motion; the caller refreshes ``obs``.

    ``gripper`` is the last commanded gripper value, so primitives that only move keep the hand as
    it is. ``steps`` counts the actions yielded. ``stall_window`` > 0 ends a servo (not reached) once
    the hand has stopped: moved less than ``STALL_DIST`` and turned less than ``STALL_ROT`` over that
    many actions, e.g. pressed against what it is descending onto; 0 runs every servo to its timeout.
    """

    obs: Observation
    gripper: float = GRIPPER_OPEN
    gains: Gains = field(default_factory=Gains)
    steps: int = 0
    log: list[str] = field(default_factory=list)
    stall_window: int = 0

    @property
    def eef(self) -> Pose:
        return eef_pose(self.obs.robot_state)

    @property
    def opening(self) -> float:
        return finger_opening(self.obs.robot_state)

    def action(self, target: Pose, speed: float = 1.0) -> np.ndarray:
        self.steps += 1
        return pose_action(self.eef, target, self.gripper, self.gains, speed)


def _reached(ctx: MotionContext, target: Pose, pos_tol: float, rot_tol: float) -> bool:
    err = float(np.linalg.norm(np.asarray(target.pos) - ctx.eef.pos))
    rerr = float(np.linalg.norm(rotation_error(ctx.eef.quat, target.quat)))
    return err <= pos_tol and rerr <= rot_tol


# A hand that moved less than this over ctx.stall_window actions has stopped. Pressed straight onto
# something it moves under 0.1 mm per action; near the arm's reach it can crawl at 0.5 mm per action and still
# arrive (a can lifted over the basket's far side from the robot's base), so only the former is a stop.
STALL_DIST = 0.0005  # m, over the window
STALL_ROT = 0.02  # rad


def _stopped(before: Pose, now: Pose) -> bool:
    moved = float(np.linalg.norm(now.pos - before.pos))
    turned = float(np.linalg.norm(rotation_error(before.quat, now.quat)))
    return moved < STALL_DIST and turned < STALL_ROT


def move_to(ctx: MotionContext, target: Pose, *, pos_tol: float = 0.01, rot_tol: float = 0.1,
            max_steps: int = 120, speed: float = 1.0) -> Motion:
    """Servo the grip site to ``target``; returns True when within tolerance, False on timeout (or,
    with ``ctx.stall_window``, once the hand has stopped short of it)."""
    seen: deque[Pose] = deque(maxlen=ctx.stall_window + 1)
    for _ in range(max_steps):
        if _reached(ctx, target, pos_tol, rot_tol):
            return True
        if ctx.stall_window:
            seen.append(ctx.eef)
            if len(seen) == seen.maxlen and _stopped(seen[0], seen[-1]):
                ctx.log.append(f"move_to {np.round(target.pos, 3).tolist()} stopped short at "
                               f"{np.round(ctx.eef.pos, 3).tolist()}: the hand no longer moves")
                return False
        yield ctx.action(target, speed)
    ok = _reached(ctx, target, pos_tol, rot_tol)
    if not ok:
        ctx.log.append(f"move_to {np.round(target.pos, 3).tolist()} timed out at "
                       f"{np.round(ctx.eef.pos, 3).tolist()}")
    return ok


def move_through(ctx: MotionContext, waypoints: Sequence[Pose], *, pos_tol: float = 0.02,
                 final_tol: float = 0.01, max_steps_each: int = 120, speed: float = 1.0) -> Motion:
    """Visit waypoints in order; intermediate ones with a loose tolerance so motion stays smooth."""
    ok = True
    for i, wp in enumerate(waypoints):
        last = i == len(waypoints) - 1
        ok = (yield from move_to(ctx, wp, pos_tol=final_tol if last else pos_tol,
                                 rot_tol=0.1 if last else 0.25, max_steps=max_steps_each,
                                 speed=speed)) and ok
    return ok


def hold(ctx: MotionContext, steps: int, target: Pose | None = None) -> Motion:
    """Hold a pose (the current one by default) for ``steps`` actions."""
    goal = target or ctx.eef
    for _ in range(steps):
        yield ctx.action(goal)
    return True


def set_gripper(ctx: MotionContext, close: bool, steps: int = GRIPPER_SETTLE_STEPS) -> Motion:
    """Open or close the hand while holding the current pose, then let the fingers settle."""
    ctx.gripper = GRIPPER_CLOSE if close else GRIPPER_OPEN
    yield from hold(ctx, steps)
    return True


def lift_to(ctx: MotionContext, z: float, *, speed: float = 1.0, max_steps: int = 80) -> Motion:
    """Go straight up (or down) to height ``z`` keeping xy and orientation."""
    return (yield from move_to(ctx, ctx.eef.with_z(z), pos_tol=0.015, rot_tol=0.25,
                               max_steps=max_steps, speed=speed))


@dataclass(frozen=True)
class Clearance:
    """Heights of a pick-and-place (m, world z). ``safe_z`` is the transport height above fixtures."""

    approach: float = 0.08  # above the grasp / place point, before descending
    lift: float = 0.12  # above the grasp point after closing
    safe_z: float = 1.15  # transport altitude: above the table's objects, below the reach stall (~1.25)
    release: float = 0.02  # above the place point when opening


def approach_and_grasp(ctx: MotionContext, grasp: Pose, clearance: Clearance = Clearance(),
                       *, descend_speed: float = 0.6) -> Motion:
    """Open, go above the grasp pose, descend, close. Returns True if the fingers stopped on something."""
    if ctx.gripper != GRIPPER_OPEN or ctx.opening < HAND_OPEN:
        yield from set_gripper(ctx, close=False, steps=8)
    above = grasp.moved(dz=clearance.approach)
    if ctx.eef.pos[2] < above.pos[2] - 0.02:  # never come in low and sideways
        yield from lift_to(ctx, above.pos[2])
    yield from move_to(ctx, above, pos_tol=0.01, rot_tol=0.08, max_steps=150)
    yield from move_to(ctx, grasp, pos_tol=0.006, rot_tol=0.08, max_steps=80, speed=descend_speed)
    yield from set_gripper(ctx, close=True)
    holding = ctx.opening > 0.002
    if not holding:
        ctx.log.append("grasp closed on nothing")
    return holding


def transport(ctx: MotionContext, destination: Pose, clearance: Clearance = Clearance(),
              *, speed: float = 1.0) -> Motion:
    """Collision-aware transfer: straight up to the safe height, across at it, then above ``destination``.

    Going up first keeps a held object (and the hand's 21 cm span) from sweeping through fixtures
    and table objects on the way.
    """
    z = max(clearance.safe_z, destination.pos[2] + clearance.approach)
    yield from lift_to(ctx, z, speed=speed)
    over = destination.with_z(z)
    # Turn the wrist during the high crossing, not while low near objects.
    ok = yield from move_to(ctx, over, pos_tol=0.015, rot_tol=0.1, max_steps=160, speed=speed)
    return ok


def place(ctx: MotionContext, place_at: Pose, clearance: Clearance = Clearance(),
          *, descend_speed: float = 0.5, retreat: float = 0.10) -> Motion:
    """Descend to ``place_at`` (the grip-site pose at which the held object rests), open, retreat up."""
    yield from transport(ctx, place_at.moved(dz=clearance.release), clearance)
    yield from move_to(ctx, place_at.moved(dz=clearance.release), pos_tol=0.008, rot_tol=0.1,
                       max_steps=100, speed=descend_speed)
    yield from set_gripper(ctx, close=False, steps=10)
    yield from lift_to(ctx, ctx.eef.pos[2] + retreat)
    return True


def pick_and_place(ctx: MotionContext, grasp: Pose, place_at: Pose,
                   clearance: Clearance = Clearance()) -> Motion:
    """Grasp at ``grasp``, lift, transport at the safe height, place with the grip site at ``place_at``.

    ``place_at`` is where the *grip site* goes: callers add the object-in-hand offset (object
    origin minus grip site at grasp time) to turn an object target into a hand target.
    """
    held = yield from approach_and_grasp(ctx, grasp, clearance)
    if not held:
        return False
    yield from lift_to(ctx, grasp.pos[2] + clearance.lift, speed=0.7)
    yield from place(ctx, place_at, clearance)
    return True


def pull_handle(ctx: MotionContext, handle: Pose, direction: Sequence[float] | np.ndarray, distance: float,
                *, standoff: float = 0.08, release: bool = True, speed: float = 0.6,
                depth: float = 0.006, lift: float = 0.0) -> Motion:
    """Grasp a handle bar with a horizontal grasp and pull it ``distance`` m along ``direction``.

    Approaches from ``standoff`` in front of the handle (along ``direction``), closes on the bar,
    drags it linearly, then (optionally) lets go and backs off along the pull direction.
    The hand aims ``depth`` m past the bar's centre: coming in along the pull axis it stops as soon as
    it is within tolerance, i.e. short of its aim, with the bar held only by the fingertips' ends.
    """
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    front = handle.at(handle.pos + d * standoff)
    yield from set_gripper(ctx, close=False, steps=6)
    yield from move_through(ctx, [front.at(front.pos + [0, 0, 0.03]), front], max_steps_each=150)
    yield from move_to(ctx, handle.at(handle.pos - d * depth), pos_tol=0.004, rot_tol=0.08, max_steps=80,
                       speed=0.5)
    yield from set_gripper(ctx, close=True)
    # ``lift`` aims the pull that far above the bar: the hand then also pushes the drawer up, which
    # frees a drawer sunk into its cabinet's base at reset (lh scenes, qpos > 0: pulled level it slipped).
    end = handle.at(handle.pos + d * distance + [0.0, 0.0, lift])
    ok = yield from move_to(ctx, end, pos_tol=0.01, rot_tol=0.15, max_steps=150, speed=speed)
    if release:
        yield from set_gripper(ctx, close=False, steps=8)
        yield from move_to(ctx, ctx.eef.at(ctx.eef.pos + d * 0.06), pos_tol=0.02, rot_tol=0.3,
                           max_steps=40)
    return ok


def push_from(ctx: MotionContext, contact: Pose, direction: Sequence[float] | np.ndarray, distance: float,
              *, standoff: float = 0.06, speed: float = 0.6, closed: bool = True, above: float = 0.03) -> Motion:
    """Push a surface: come in ``standoff`` before ``contact`` (against ``direction``), push through.

    Used to close drawers and doors; the hand is closed so the fingertips form a flat pusher. The hand
    arrives ``above`` m over the start point and then goes down to it.
    """
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    if closed:
        yield from set_gripper(ctx, close=True, steps=6)
    start = contact.at(contact.pos - d * standoff)
    yield from move_through(ctx, [start.at(start.pos + [0, 0, above]), start], max_steps_each=150)
    end = contact.at(contact.pos + d * distance)
    ok = yield from move_to(ctx, end, pos_tol=0.01, rot_tol=0.2, max_steps=120, speed=speed)
    yield from move_to(ctx, ctx.eef.at(ctx.eef.pos - d * 0.05), pos_tol=0.02, rot_tol=0.3, max_steps=40)
    return ok


def rotate_grasped(ctx: MotionContext, axis_point: Sequence[float] | np.ndarray, angle: float, *,
                   step: float = 0.12, axis: str = "z") -> Motion:
    """Rotate the hand (holding a knob) by ``angle`` rad about a world axis through ``axis_point``.

    The position follows the arc so that an off-centre grasp point keeps its place on the knob.
    """
    start = ctx.eef
    centre = np.asarray(axis_point, float)
    n = max(1, int(np.ceil(abs(angle) / step)))
    ok = True
    for k in range(1, n + 1):
        r = Rotation.from_euler(axis, angle * k / n)
        pos = centre + r.apply(start.pos - centre)
        target = Pose(pos, (r * start.rotation).as_quat())
        ok = yield from move_to(ctx, target, pos_tol=0.01, rot_tol=0.06, max_steps=25)
    return ok


def turn_knob(ctx: MotionContext, knob: Pose, angle: float, *, approach: float = 0.08,
              pre_rotate: float = 0.0) -> Motion:
    """Grasp a knob from above at ``knob`` (top-down pose, optionally pre-rotated), turn, release."""
    if pre_rotate:
        knob = Pose(knob.pos, (Rotation.from_euler("z", pre_rotate) * knob.rotation).as_quat())
    yield from set_gripper(ctx, close=False, steps=6)
    yield from move_to(ctx, knob.moved(dz=approach), pos_tol=0.01, rot_tol=0.08, max_steps=150)
    yield from move_to(ctx, knob, pos_tol=0.006, rot_tol=0.08, max_steps=80, speed=0.5)
    yield from set_gripper(ctx, close=True, steps=10)
    ok = yield from rotate_grasped(ctx, knob.pos, angle)
    yield from set_gripper(ctx, close=False, steps=8)
    yield from lift_to(ctx, ctx.eef.pos[2] + approach)
    return ok


HOME = Pose(np.array([-0.20, 0.0, 1.17]), top_down_quat())  # about LIBERO's initial grip-site pose


def tilt_from_vertical(pose: Pose) -> float:
    """Angle (rad) between the gripper's pointing axis (site z) and straight down."""
    z = pose.rotation.as_matrix()[:, 2]
    return float(np.arccos(np.clip(-z[2], -1.0, 1.0)))


def go_home(ctx: MotionContext, home: Pose = HOME, *, backoff: Sequence[float] | None = None) -> Motion:
    """Return to a neutral top-down pose: back off (default: straight up 5 cm), then servo home.

    Used between skills: after a horizontal handle grasp the arm's posture makes large wrist turns
    near objects stall, while from home every skill starts as it does from LIBERO's initial state.
    """
    off = np.array([0.0, 0.0, 0.05]) if backoff is None else np.asarray(backoff, float)
    yield from move_to(ctx, ctx.eef.at(ctx.eef.pos + off), pos_tol=0.02, rot_tol=3.2, max_steps=30)
    return (yield from move_to(ctx, home, pos_tol=0.03, rot_tol=0.15, max_steps=150))


def ensure_upright(ctx: MotionContext, max_tilt: float = 0.3, home: Pose = HOME) -> Motion:
    """Go home first when the hand is tilted away from top-down by more than ``max_tilt`` rad."""
    if tilt_from_vertical(ctx.eef) > max_tilt:
        return (yield from go_home(ctx, home))
    return True


class MotionExecutor:
    """Steps a motion generator one action per ``act(obs)``; returns None once it has finished."""

    def __init__(self, ctx: MotionContext, motion: Motion | Callable[[MotionContext], Motion]):
        self.ctx = ctx
        self._gen: Motion = motion(ctx) if callable(motion) and not hasattr(motion, "send") else motion  # type: ignore[assignment]
        self.done = False
        self.result: bool | None = None

    def act(self, obs: Observation) -> np.ndarray | None:
        if self.done:
            return None
        self.ctx.obs = obs
        try:
            return next(self._gen)
        except StopIteration as stop:
            self.done = True
            self.result = bool(stop.value) if stop.value is not None else None
            return None
