"""Grounding: each symbolic action of a plan becomes motion primitives with concrete target poses.

Poses come from perception at the moment each action starts (re-perceived, noisy), the grasp
parameters from the object table. Pick = open, approach above, descend, close, lift; place-on /
stack / place-in = transport at the safe height, descend so the held object's origin comes to
rest on the target surface, open, retreat. The in-hand offset is re-estimated from perception after
the lift, so a grasp that slipped a little is still placed where the object (not the hand) must go.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from policies import primitives as P
from policies.tamp.drawers import push_shut
from policies.tamp.fitting import centred, fitting_turns, inside
from policies.tamp.geometry import (
    Obstacle,
    box_obstacle,
    clearance_report,
    drawer_walls,
    home_yaw,
    wedged_joints,
    wrist_turn,
)
from policies.tamp.grasping import (
    PlaceQuery,
    choose_grasp,
    finger_heading,
    grasp_of,
    place_hand_gap,
    wrap_half_pi,
)
from policies.tamp.knowledge import HandModel, ObjectTable
from policies.tamp.lay import lay_motion
from policies.tamp.planner import PlanStep
from policies.tamp.problem import TABLE_REGION, SceneModel, build_scene, footprint_of, sharer, yaw_of
from policies.tamp.sharing import side_by_side
from sim.types import ObjectPose

PLACE_MARGIN = 0.01  # release the object this much above where it would rest
CARRY_MARGIN = 0.03  # a carried object passes this far above (and beside) what it must clear
WIDE_TURN = 1.8  # wrist turns wider than this (rad) are split in two so the controller takes that way
MAX_CARRY_Z = 1.24  # the grip site's highest transport height: above ~1.25 the arm stalls at its reach
RISE_FRACTION = 0.4  # a lifted object must rise this share of the lift (perception noise: std 1 cm at severity 0.5)
# A start this close to (or behind) the near reach limit goes home first. 2 cm was not enough: on lh02
# seed 1 the stove-knob turn left the hand at x = -0.375, 5 mm inside, and the lift from there ran
# joint 5 into its stop (TAMP timed out with 356 of 400 actions clipped); going home first, it succeeds.
UNFOLD_MARGIN = 0.05
MAX_START_TILT = 0.3  # rad: a start tilted more than this goes home first
WEDGED_HOME_STAGES = 6  # homing a wedged arm: this many 40-step legs, each toward a freshly chosen yaw
ELBOW = 4  # the Panda's elbow joint (1-based)
ELBOW_UNFOLD = (0.10, 0.0, 0.03)  # m: away from the base (and a little up), which unfolds a folded elbow
_PICKS = ("pick", "pick-from", "pick-laden", "unload-0", "unload-1", "unload-2")
_PLACES = ("place-on", "place-on-roomy", "place-in", "stack", "lay-on", "load")
FINGERTIP_CLEAR = 0.004  # loading beside another content: the fingertips pass this far above its top
GRASP_REACHED = 0.02  # m: a grasp descent that ended higher than this above its target did not reach the object
# A wide object held by its edge (a plate by its rim) swings about the fingers to hang from them when
# lifted: two pads give no grip against that turn. Set down hanging, it lands on edge and falls anywhere.
# So it is set down the way it swung up, reversed: its lowest edge onto the surface, then the hand
# swings over that edge until the object lies flat again where it is to go.
SWING_ARM = 0.04  # m: a grasp this far (horizontally) from the object's origin can swing it
SWUNG_TILT = np.radians(45.0)  # the lifted object tilted more than this: it hangs
FLAT_ASPECT = 0.5  # flat: its height at most this share of its footprint's radius (a plate: 0.23)
SWING_STEPS = 8  # waypoints of the hand's arc over the edge


@dataclass
class GroundingLog:
    """What the executor did, step by step (for the run report and the failure reason)."""

    events: list[str] = field(default_factory=list)
    failed_step: str | None = None
    reason: str | None = None


def unknown_obstacle(name: str, pose: ObjectPose, hand: HandModel) -> Obstacle:
    """An object outside the set, as an obstacle: its perceived box (measured as it lies now, world z up, turned
    by its heading: a yawed box up to the box's top), else, where perception gives no box, the hand model's
    conservative column (0.3 m tall). A 14.5 cm ketchup bottle taken for 30 cm made the wrist over it "collide"
    in every grasp of the bowl beside it."""
    p = np.asarray(pose.position, float)
    if pose.box is None:
        return Obstacle(p, hand.unknown_radius, float(p[2]) + hand.unknown_height, label=name)
    lo, hi = (np.asarray(b, float) for b in pose.box)
    return box_obstacle(p, yaw_of(np.asarray(pose.quaternion, float)), 0.5 * (lo + hi)[:2], 0.5 * (hi - lo)[:2],
                        float(p[2] + hi[2]), name)


def _tilt(quat_xyzw: Sequence[float] | np.ndarray) -> float:
    """The angle between an object's up axis and the world's (rad)."""
    x, y, _, _ = (float(v) for v in quat_xyzw)
    return float(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)))


class PlanGrounder:
    """Turns a plan into one motion (a generator of OSC_POSE actions), re-perceiving per action."""

    def __init__(self, plan: Sequence[PlanStep], table: ObjectTable, clearance: P.Clearance | None = None,
                 zones: Mapping[str, np.ndarray] | None = None):
        self.plan = list(plan)
        self.zones = dict(zones or {})
        self.table = table
        self.clearance = clearance or P.Clearance()
        self.log = GroundingLog()
        self._held: str | None = None
        self._in_hand: np.ndarray | None = None  # object origin minus grip site, while held
        self._grasp_quat: np.ndarray | None = None
        # held swung to hang: the horizontal direction from its origin to the grip before it swung, and
        # the grip's height above its origin then (SWING_ARM)
        self._swung: tuple[np.ndarray, float] | None = None
        self._cursor = 0  # index of the plan step being executed
        # (object, region): its place there and its turn as it is set down, square to the region (sharing.py)
        self._set_at: dict[tuple[str, str], tuple[np.ndarray, float]] = {}

    def _scene(self, ctx: P.MotionContext) -> SceneModel:
        obs = ctx.obs
        return build_scene(obs.perception, obs.articulation, obs.robot_state, self.table, self.zones)

    def motion(self, ctx: P.MotionContext) -> P.Motion:
        yield from self._unfold(ctx)
        for i, step in enumerate(self.plan):
            self._cursor = i
            if step.action in _PICKS:
                ok = (yield from self._make_room(ctx, step.args[0])) and (yield from self._pick(ctx, step))
            elif step.action in _PLACES:
                ok = yield from self._place(ctx, step)
            elif step.action == "push-shut":
                ok = yield from self._push_shut(ctx, step)
            else:  # the domain and this table must agree; a new action needs a grounding here
                ok = False
                self.log.reason = f"no grounding for action {step.action!r}"
            self.log.events.append(f"{step} -> {'ok' if ok else 'failed'}")
            if not ok:
                self.log.failed_step = str(step)
                self.log.reason = self.log.reason or f"{step} failed: {'; '.join(ctx.log[-2:]) or 'unknown'}"
                return False
        return True

    def _push_shut(self, ctx: P.MotionContext, step: PlanStep) -> P.Motion:
        name = step.args[0]
        ref = self._scene(ctx).regions.get(name)
        ftype = self.table.fixture_type(ref.fixture) if ref is not None else None
        body = self.table.fixtures[ftype].body if ftype is not None else None
        if ref is None or body is None or ref.spec.joint is None:
            self.log.reason = f"{name} is no longer perceived as a drawer of a known fixture with a body"
            return False
        return (yield from push_shut(ctx, ref, body, f"{ref.fixture}_{ref.spec.joint}"))

    def _unfold(self, ctx: P.MotionContext) -> P.Motion:
        """Start from a neutral pose when another policy left the arm in an awkward one: the hand
        tilted (after a drawer-handle grasp) or pulled in near the base (after turning the stove
        knob, the elbow is at its limit and every move from there runs a joint into its stop)."""
        folded = float(ctx.eef.pos[0]) < self.table.hand.reach_x[0] + UNFOLD_MARGIN
        if not folded and P.tilt_from_vertical(ctx.eef) <= MAX_START_TILT:
            return True
        stuck = wedged_joints(ctx.obs.robot_state[:7])
        self.log.events.append(f"unfold: start pose {np.round(ctx.eef.pos, 3).tolist()} "
                               f"({'near the base' if folded else 'hand tilted'}"
                               f"{f', joints {stuck} at their stops' if stuck else ''}), going home first")
        if not stuck:
            yield from P.go_home(ctx, backoff=(0.0, 0.0, 0.03))
            return True
        if ELBOW in stuck and folded:
            # The elbow folded to its stop with the hand near the base (bc_articulated's stove-knob turn, lh07
            # seed 1): any turn of the hand from there runs it further in (137 of 400 actions clipped), but a
            # move straight away from the base unfolds it. Move out first, the hand kept as it is.
            yield from P.move_to(ctx, ctx.eef.at(ctx.eef.pos + np.array(ELBOW_UNFOLD)), pos_tol=0.02, rot_tol=3.2,
                                 max_steps=40)
            self.log.events.append(f"unfold: elbow out to {np.round(ctx.eef.pos, 3).tolist()} first")
        # Wedged: head home toward whichever top-down yaw the wrist can turn to, re-chosen as it goes.
        for _ in range(WEDGED_HOME_STAGES):
            yaw = home_yaw(ctx.obs.robot_state[:7], ctx.eef)
            if (yield from P.move_to(ctx, P.top_down_pose(P.HOME.pos, yaw), pos_tol=0.03, rot_tol=0.15,
                                     max_steps=40)):
                break
        return True

    def _pick(self, ctx: P.MotionContext, step: PlanStep, room_for: str | None = None) -> P.Motion:
        """``room_for``: picked to be moved within that region (making room), not for a step of the plan."""
        obj = step.args[0]
        pose = ctx.obs.perception.get(obj)
        otype = self.table.object_type(obj)
        if pose is None or otype is None:
            self.log.reason = f"{obj} is no longer perceived"
            return False
        spec = self.table.objects[otype]
        place = self._next_place(ctx, obj) if room_for is None else \
            self._place_query(self._scene(ctx), ctx, obj, room_for, "place-on")
        obstacles = self._obstacles(ctx, obj)
        grasp, gap = choose_grasp(spec, pose.position, pose.quaternion, obstacles, self.table.hand, place)
        _, nearest = clearance_report(grasp, obstacles, self.table.hand)
        self.log.events.append(f"grasp {obj} at {np.round(grasp.pos, 3).tolist()} "
                               f"(arm clearance {gap:.3f} m, nearest: {nearest})")
        grip = grasp_of(spec)
        clearance = P.Clearance(approach=grip.approach_height, lift=grip.lift_height,
                                safe_z=self.clearance.safe_z, release=self.clearance.release)
        if ctx.eef.pos[2] < clearance.safe_z - 0.03:
            # Leave wherever the hand is (perhaps in front of a drawer another policy just opened)
            # straight up first: a sideways move at that height is what pushes fixtures around.
            yield from P.lift_to(ctx, clearance.safe_z)
        # Cross to above the grasp at the safe height and turn the wrist there: the hand's 21 cm
        # span sweeping low is what knocks objects and pushes open drawers shut. Then descend. An
        # object standing high (a bowl on the cabinet, top at 1.18 m) raises that height so the
        # fingertips pass over it: at the default 1.15 m the hand swept lh03's bowl 6 cm aside.
        top = float(pose.position[2]) + spec.height - self.table.hand.finger_bottom + CARRY_MARGIN
        high = max(clearance.safe_z, float(ctx.eef.pos[2]), min(top, MAX_CARRY_Z))
        now_yaw = finger_heading(ctx.eef) - np.pi / 2
        # The place may turn the object (a pan's handle kept in reach): joint 7 must have room for that too.
        spin = place_hand_gap(grasp, pose.position, place, self.table.hand, spins=place.turns(spec)).spin \
            if place is not None and place.turns(spec) != (0.0,) else 0.0
        yaw = wrist_turn(ctx.obs.robot_state[:7], ctx.eef, finger_heading(grasp) - np.pi / 2,
                         then=np.array([0.0, 0.0, spin]) if spin else None)
        grasp = P.top_down_pose(grasp.pos, yaw)
        self.log.events.append(f"wrist from {np.degrees(now_yaw):.0f} to {np.degrees(yaw):.0f} deg"
                               f"{f' (then turned {np.degrees(spin):.0f} at the place)' if spin else ''}, "
                               f"joint 7 at {float(ctx.obs.robot_state[6]):.2f}")
        if abs(yaw - now_yaw) > WIDE_TURN:  # the long way round: turn in two halves so it goes that way
            mid = np.asarray(ctx.eef.pos, float) + 0.5 * (np.array([grasp.pos[0], grasp.pos[1], high]) - ctx.eef.pos)
            yield from P.move_to(ctx, P.top_down_pose(mid, now_yaw + 0.5 * (yaw - now_yaw)),
                                 pos_tol=0.03, rot_tol=0.2, max_steps=80)
        yield from P.move_to(ctx, P.Pose(np.array([grasp.pos[0], grasp.pos[1], high]), grasp.quat),
                             pos_tol=0.015, rot_tol=0.1, max_steps=160)
        held = yield from P.approach_and_grasp(ctx, grasp, clearance)
        if not held:
            self.log.reason = f"grasp of {obj} closed on nothing (perceived at {np.round(pose.position, 3).tolist()})"
            return False
        # a descent that ended well above the grasp came down on something else (an open drawer over the object):
        # whatever the lift shows next, that is the reason
        above = float(ctx.eef.pos[2]) - float(grasp.pos[2])
        stopped = (f"the hand stopped {above:.3f} m above the grasp of {obj} (nearest at the grasp: {nearest}): "
                   "it came down on something else") if above > GRASP_REACHED else None
        level = ctx.eef.pos - np.asarray(pose.position, float)  # the grip from the object's origin, before lifting
        yield from P.lift_to(ctx, grasp.pos[2] + clearance.lift, speed=0.7)
        if ctx.opening < 0.002:
            self.log.reason = stopped or f"{obj} slipped out of the hand while lifting"
            return False
        now = ctx.obs.perception.get(obj)
        if now is not None and float(now.position[2]) - float(pose.position[2]) < RISE_FRACTION * clearance.lift:
            # the fingers stopped on something, but not on it (a drawer's front, a neighbour's rim)
            self.log.reason = stopped or (
                f"{obj} did not rise with the hand (up {float(now.position[2] - pose.position[2]):.3f} m "
                f"of {clearance.lift:.2f}): the grasp closed on something else"
            )
            return False
        self._held = obj
        self._grasp_quat = grasp.quat
        lifted = np.asarray(now.position if now is not None else pose.position, float)
        self._in_hand = lifted - ctx.eef.pos
        self._swung = None
        arm = float(np.linalg.norm(level[:2]))
        flat = spec.height <= FLAT_ASPECT * spec.footprint_radius
        if now is not None and flat and arm >= SWING_ARM and _tilt(now.quaternion) > SWUNG_TILT:
            self._swung = (level[:2] / arm, float(level[2]))
            self.log.events.append(f"{obj} swung to hang from the fingers (tilted "
                                   f"{np.degrees(_tilt(now.quaternion)):.0f} deg): it is set down edge first")
        return True

    def _make_room(self, ctx: P.MotionContext, obj: str) -> P.Motion:
        """Before picking ``obj`` for a shared surface where one thing already stands (policies/tamp/sharing.py):
        decide where each goes, and move the one standing there to its end first if it must."""
        nxt = next((st for st in self.plan[self._cursor + 1:] if st.action in _PLACES and st.args[0] == obj), None)
        if nxt is None or nxt.action != "place-on":
            return True
        target = nxt.args[1]
        scene = self._scene(ctx)
        other = sharer(scene, target, obj)
        if other is None:
            return True
        ref = scene.regions[target]
        held, standing = ctx.obs.perception.get(obj), ctx.obs.perception.get(other)
        if held is None or standing is None or ref.spec.place_half_size is None:
            return True
        radius = {n: self.table.objects[scene.movables[n]].footprint_radius for n in (obj, other)}
        places = side_by_side(ref.centre, ref.yaw, ref.spec.place_half_size, np.asarray(standing.position),
                              footprint_of(standing, radius[other]), footprint_of(held, radius[obj]))
        if places is None:  # the planner took the region for free by a footprint like the standing one's
            self.log.reason = (f"no room for {obj} beside {other} on {target}: the two fit side by side along "
                               "neither axis of its goal box")
            return False
        self._set_at[(obj, target)] = (places.held, places.turn_held)
        if not places.moves:
            self.log.events.append(f"{obj} goes beside {other} on {target} at {np.round(places.held, 3).tolist()}")
            return True
        self.log.events.append(f"making room on {target}: {other} to {np.round(places.standing, 3).tolist()}, "
                               f"then {obj} beside it at {np.round(places.held, 3).tolist()}")
        self._set_at[(other, target)] = (places.standing, places.turn_standing)
        moved = (yield from self._pick(ctx, PlanStep("pick", (other, target)), room_for=target)) and \
            (yield from self._place(ctx, PlanStep("place-on", (other, target))))
        self.log.events.append(f"(make room: {other} on {target}) -> {'ok' if moved else 'failed'}")
        return moved

    def _next_place(self, ctx: P.MotionContext, obj: str) -> PlaceQuery | None:
        """Where the plan will put ``obj`` next, so the grasp can be chosen to fit there too."""
        for step in self.plan[self._cursor + 1:]:
            if step.action == "lay-on" and step.args[0] == obj:
                return None  # laid with the wrist turned square to its roll (lay.py), whatever the grasp's yaw
            if step.action in _PLACES and step.args[0] == obj:
                return self._place_query(self._scene(ctx), ctx, obj, step.args[1], step.action, step.args[2:])
        return None

    def _obstacles(self, ctx: P.MotionContext, obj: str, exclude: tuple[str, ...] = ()) -> list[Obstacle]:
        """Every other perceived object as a disc with a top (known types: their size; unknown: the
        hand model's conservative default, tall), every fixture body as a box, and the walls of
        every open drawer."""
        hand = self.table.hand
        out = []
        for name, pose in ctx.obs.perception.items():
            if name == obj or name in exclude:
                continue
            p = np.asarray(pose.position, float)
            ftype = self.table.fixture_type(name)
            if ftype:
                body = self.table.fixtures[ftype].body
                if body is not None:
                    yaw = yaw_of(np.asarray(pose.quaternion, float))
                    out.append(box_obstacle(p, yaw, body.offset, body.half_size, float(p[2]) + body.top,
                                            f"{name} body"))
                continue
            otype = self.table.object_type(name)
            if otype:
                spec = self.table.objects[otype]
                out.append(Obstacle(p, spec.footprint_radius, float(p[2]) + spec.height, label=name))
            else:
                out.append(unknown_obstacle(name, pose, hand))
        # An open drawer sticks out of its cabinet into the workspace: its walls are obstacles, and
        # between them is where a hand reaching into it must fit.
        scene = self._scene(ctx)
        for ref in scene.regions.values():
            if ref.spec.joint is not None and ("is-open", ref.name) in scene.facts:
                out += drawer_walls(ref.centre, ref.yaw, ref.spec.half_size, float(ref.centre[2]) + hand.drawer_wall,
                                    hand.drawer_wall_thickness, hand.drawer_front_depth, ref.name)
        return out

    def _place(self, ctx: P.MotionContext, step: PlanStep) -> P.Motion:
        obj, target = step.args[0], step.args[1]
        if self._held != obj or self._in_hand is None or self._grasp_quat is None:
            self.log.reason = f"asked to place {obj} while holding {self._held}"
            return False
        if step.action == "lay-on":
            return (yield from self._lay(ctx, obj, target))
        query = self._place_query(self._scene(ctx), ctx, obj, target, step.action, step.args[2:])
        if query is None:
            self.log.reason = f"target {target} is no longer perceived"
            return False
        if self._swung is not None and step.action in ("place-on", "place-on-roomy"):
            return (yield from self._set_down_swung(ctx, obj, query))
        if step.action == "load":
            query = self._over_neighbours(query)
        hand_now = P.Pose(ctx.eef.pos, self._grasp_quat)
        obj_now = ctx.eef.pos + self._in_hand  # where the held object's origin is, from perception after the lift
        spec = self.table.objects[self.table.object_type(obj) or ""]
        there = place_hand_gap(hand_now, obj_now, query, self.table.hand, spins=query.turns(spec))
        obj_goal = np.array([there.xy[0], there.xy[1], query.z])
        hand = there.hand
        carry = self._carry_clearance(obj, obj_now, obj_goal, query.obstacles)
        turned = f", turned {np.degrees(there.spin):.0f} deg" if there.spin else ""
        self.log.events.append(
            f"place {obj} at {np.round(obj_goal, 3).tolist()} "
            f"(hand {np.round(hand.pos, 3).tolist()}, in-hand {np.round(self._in_hand, 3).tolist()}{turned}, "
            f"arm clearance {there.clearance:.3f} m, carried at z {carry.safe_z:.3f})"
        )
        yield from P.place(ctx, hand, carry)
        yield from P.lift_to(ctx, max(ctx.eef.pos[2], self.clearance.safe_z - 0.05))
        self._held = None
        self._in_hand = None
        return True

    def _set_down_swung(self, ctx: P.MotionContext, obj: str, query: PlaceQuery) -> P.Motion:
        """Set down a held object that hangs from the fingers (SWING_ARM) so that it lies flat with its origin
        at the place's first candidate: its far edge comes down onto the surface first, where the object's
        origin lies that edge's distance short of the place, away from the grip; then the hand swings on
        an arc about that edge, the object turning in the fingers as it swung, until it lies level."""
        assert self._swung is not None and self._grasp_quat is not None
        u, grip_up = self._swung
        spec = self.table.objects[self.table.object_type(obj) or ""]
        seen = ctx.obs.perception.get(obj)
        if seen is None:
            self.log.reason = f"{obj} is no longer perceived in the hand"
            return False
        centre = np.asarray(seen.position, float)
        down = centre - ctx.eef.pos
        edge = centre + spec.footprint_radius * down / max(float(np.linalg.norm(down)), 1e-9)  # its lowest point
        reach = float(np.linalg.norm(ctx.eef.pos - edge))  # grip to edge, the arc's radius
        goal = np.asarray(query.candidates[0], float)[:2]
        surface = query.z - PLACE_MARGIN - spec.place.rest_height
        pivot = np.array([*(goal - spec.footprint_radius * u), surface + 0.005])
        start = pivot + (ctx.eef.pos - edge)
        self.log.events.append(
            f"set down {obj} edge first at {np.round(pivot, 3).tolist()} (hanging {np.round(down, 3).tolist()} below "
            f"the grip), then over the edge toward {np.round(u, 2).tolist()} to lie at {np.round(goal, 3).tolist()}")
        carry = self._carry_clearance(obj, centre, np.array([*goal, query.z]), query.obstacles)
        yield from P.transport(ctx, P.Pose(start, self._grasp_quat), replace(carry, approach=0.05))
        yield from P.move_to(ctx, P.Pose(start, self._grasp_quat), pos_tol=0.008, rot_tol=0.1, max_steps=100,
                             speed=0.5)
        # the arc from where the grip is over the edge to where it is when the object lies level
        lean = start - pivot
        first = float(np.arctan2(float(np.dot(lean[:2], u)), float(lean[2])))
        last = float(np.arccos(np.clip((grip_up + spec.place.rest_height + 0.005) / reach, -1.0, 1.0)))
        for th in np.linspace(first, last, SWING_STEPS)[1:]:
            at = pivot + reach * np.array([np.sin(th) * u[0], np.sin(th) * u[1], np.cos(th)])
            yield from P.move_to(ctx, P.Pose(at, self._grasp_quat), pos_tol=0.01, rot_tol=0.15, max_steps=40, speed=0.4)
        yield from P.set_gripper(ctx, close=False, steps=10)
        yield from P.lift_to(ctx, max(ctx.eef.pos[2] + 0.10, self.clearance.safe_z - 0.05))
        self._held = None
        self._in_hand = None
        self._swung = None
        return True

    def _lay(self, ctx: P.MotionContext, obj: str, target: str) -> P.Motion:
        ref = self._scene(ctx).regions.get(target)
        if ref is None:
            self.log.reason = f"target {target} is no longer perceived"
            return False
        why = yield from lay_motion(ctx, obj, ref, self.log.events.append)
        self._held = None
        self._in_hand = None
        if why is not None:
            self.log.reason = why
        return why is None

    def _carry_clearance(self, obj: str, start: np.ndarray, goal: np.ndarray,
                         obstacles: Sequence[Obstacle]) -> P.Clearance:
        """The transport height for a held object: the usual safe height, or higher where the object
        hanging under the hand would otherwise sweep through something on the way (an open drawer's
        front wall, the cabinet top), capped below the arm's reach stall."""
        spec = self.table.objects[self.table.object_type(obj) or ""]
        assert self._in_hand is not None
        hang = float(-self._in_hand[2]) + spec.place.rest_height  # grip site to the object's bottom
        path = [np.asarray(start, float)[:2] + t * (np.asarray(goal, float)[:2] - np.asarray(start, float)[:2])
                for t in np.linspace(0.0, 1.0, 15)]
        tops = [ob.top for ob in obstacles
                if min(ob.distance(q) for q in path) < spec.footprint_radius + CARRY_MARGIN]
        needed = max(tops, default=0.0) + hang + CARRY_MARGIN
        safe = float(np.clip(needed, self.clearance.safe_z, MAX_CARRY_Z))
        return P.Clearance(approach=self.clearance.approach, lift=self.clearance.lift, safe_z=safe,
                           release=self.clearance.release)

    def _place_query(self, scene: SceneModel, ctx: P.MotionContext, obj: str, target: str,
                     action: str, more: Sequence[str] = ()) -> PlaceQuery | None:
        """Candidate resting positions of ``obj``'s origin on / in ``target`` (best first) with the
        obstacles around them; None when the target is not perceived. ``more``: the action's further
        arguments (a load's spot)."""
        if action == "load":
            return self._load_query(scene, ctx, obj, target, more[0])
        found = self._target_surface(scene, ctx, obj, target, action)
        if found is None:
            return None
        xy, surface_z = found
        otype = self.table.objects[self.table.object_type(obj) or ""]
        z = surface_z + otype.place.rest_height + PLACE_MARGIN
        candidates = [np.asarray(xy, float)]
        ref = scene.regions.get(target)
        if action == "place-in" and ref is not None and ref.spec.place_half_size is not None:
            # Inside a drawer: any origin within the goal's box will do; the hand must fit between
            # the walls, so offer a grid and let the hand's clearance choose.
            hx, hy = ref.spec.place_half_size
            c, s_ = np.cos(ref.yaw), np.sin(ref.yaw)
            for u in np.linspace(-hx, hx, 5):
                for v in np.linspace(-hy, hy, 5):
                    if u or v:
                        candidates.append(np.asarray(xy, float) + np.array([c * u - s_ * v, s_ * u + c * v]))
        exclude = ((target,) if action == "stack" else ()) + self._riding(ctx, obj)
        obstacles = tuple(self._obstacles(ctx, obj, exclude))
        contents = tuple(ob for ob in obstacles if ob.half_size is None and ref.contains_xy(ob.centre)  # type: ignore[union-attr]
                         and surface_z - 0.15 < float(ob.centre[2]) < surface_z + 0.03) if len(candidates) > 1 else ()
        spins: tuple[float, ...] | None = None
        at_spin: tuple[tuple[float, np.ndarray], ...] = ()
        if (obj, target) in self._set_at:  # square to the region first, as the room beside was measured
            turn = self._set_at[(obj, target)][1]
            spins = (turn, *(t for t in otype.place.spins if t != turn))
        elif ref is not None and not ref.spec.roomy and (seen := ctx.obs.perception.get(obj)) is not None \
                and seen.box is not None:
            yaw = yaw_of(np.asarray(seen.quaternion, float))
            fit = fitting_turns(seen.box, yaw, ref.yaw, ref.spec.half_size)
            if fit:  # narrower than it is as it stands: turned to fit, its box centred where the region is
                at_spin = tuple((t, centred(xy, seen.box, yaw + t, ref.yaw)) for t in fit)
                spins = (*fit, *(t for t in otype.place.spins if t not in fit))
            elif action == "place-in" and ref.spec.joint is None:
                # dropped into a container (a drawer's hand-clearance grid aside): over its interior only
                turned, half = yaw + otype.place.spins[0], ref.spec.half_size
                candidates = [centred(xy, seen.box, turned, ref.yaw)] + [
                    c for c in candidates[1:] if inside(c, seen.box, turned, ref.centre, ref.yaw, half)]
        return PlaceQuery(tuple(candidates), float(z), obstacles, spins=spins, contents=contents,
                          held_radius=otype.footprint_radius, at_spin=at_spin)

    def _load_query(self, scene: SceneModel, ctx: P.MotionContext, obj: str, carrier: str,
                    spot: str) -> PlaceQuery | None:
        """Set ``obj`` at one of a carrier's spots, its long axis along the carrier's x (so two lie side
        by side): turned by whichever of the two aligning turns is smaller."""
        pose, here = ctx.obs.perception.get(carrier), ctx.obs.perception.get(obj)
        ctype, otype = self.table.object_type(carrier), self.table.object_type(obj)
        if pose is None or here is None or ctype is None or otype is None or spot not in scene.spots:
            return None
        surface_z = float(pose.position[2]) + self.table.objects[ctype].support_height
        z = surface_z + self.table.objects[otype].place.rest_height + PLACE_MARGIN
        align = wrap_half_pi(scene.yaws[carrier] - yaw_of(np.asarray(here.quaternion, float)))
        spins = (align, align - np.pi if align > 0 else align + np.pi)
        obstacles = self._obstacles(ctx, obj, (carrier,))
        return PlaceQuery((scene.spots[spot][1].copy(),), float(z), tuple(obstacles), spins)

    def _over_neighbours(self, query: PlaceQuery) -> PlaceQuery:
        """Loading beside another content: release high enough that the fingertips (one of them comes
        down between the two) pass over its top. The pudding, 2.7 cm tall, drops ~1 cm beside the
        1.7 cm butter; set lower, the finger lands on the butter."""
        assert self._in_hand is not None
        spot = query.candidates[0]
        tops = [o.top for o in query.obstacles
                if float(np.linalg.norm(o.centre[:2] - spot)) < o.radius + 0.03]
        if not tops:
            return query
        need = max(tops) + FINGERTIP_CLEAR - self.table.hand.finger_bottom + float(self._in_hand[2])
        return replace(query, z=max(query.z, need))

    def _riding(self, ctx: P.MotionContext, obj: str) -> tuple[str, ...]:
        """What lies in a carrier (a pan's contents) travels with it: not an obstacle on its way. Counted
        as obstacles, lh02's butter and pudding (outside the set: 30 cm tall as far as TAMP knows) sent
        the carried pan up to the arm's highest transport height, and the pudding fell over on the way."""
        spec = self.table.objects.get(self.table.object_type(obj) or "")
        base = ctx.obs.perception.get(obj)
        if spec is None or not spec.carrier or base is None:
            return ()
        at = np.asarray(base.position, float)
        out = []
        for name, pose in ctx.obs.perception.items():
            p = np.asarray(pose.position, float)
            if name != obj and float(np.linalg.norm(p[:2] - at[:2])) < spec.footprint_radius \
                    and 0.0 < float(p[2] - at[2]) < 0.15:
                out.append(name)
        return tuple(out)

    def _target_surface(self, scene: SceneModel, ctx: P.MotionContext, obj: str, target: str,
                        action: str) -> tuple[np.ndarray, float] | None:
        if action == "stack":
            pose = ctx.obs.perception.get(target)
            ttype = self.table.object_type(target)
            if pose is None or ttype is None:
                return None
            p = np.asarray(pose.position, float)
            spec = self.table.objects[ttype]
            # Release above the support's top (a bowl's rim), never inside it: open fingers inside a
            # bowl press on its wall and lift it with the hand. The object drops onto the support.
            return p[:2], float(p[2] + max(spec.support_height, spec.height))
        ref = scene.regions.get(target)
        if ref is None:
            return None
        if target == TABLE_REGION or ref.spec.roomy:
            return self._free_spot(scene, obj), float(ref.centre[2])
        if (obj, target) in self._set_at:
            return self._set_at[(obj, target)][0].copy(), float(ref.centre[2])
        return ref.centre[:2].copy(), float(ref.centre[2])

    def _free_spot(self, scene: SceneModel, obj: str) -> np.ndarray:
        """A table spot in easy reach, as far as possible from every other perceived object."""
        others = [p for n, p in scene.poses.items() if n != obj]
        others += [r.centre for n, r in scene.regions.items() if not r.spec.roomy]
        best, best_d = np.array([-0.10, 0.0]), -1.0
        for x in np.linspace(-0.25, 0.05, 7):
            for y in np.linspace(-0.20, 0.20, 9):
                d = min((float(np.linalg.norm(np.array([x, y]) - q[:2])) for q in others), default=1.0)
                if d > best_d:
                    best, best_d = np.array([x, y]), d
        return best
