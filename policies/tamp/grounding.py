"""Grounding: each symbolic action of a plan becomes motion primitives with concrete target poses.

Poses come from perception at the moment each action starts (re-perceived, noisy), the grasp
parameters from the object table. Pick = open, approach above, descend, close, lift; place-on /
stack / place-in = transport at the safe height, descend so the held object's origin comes to
rest on the target surface, open, retreat. The in-hand offset is re-estimated from perception after
the lift, so a grasp that slipped a little is still placed where the object (not the hand) must go.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from policies import primitives as P
from policies.tamp.knowledge import HandModel, ObjectTable, ObjectType
from policies.tamp.planner import PlanStep
from policies.tamp.problem import TABLE_REGION, SceneModel, build_scene, yaw_of

PLACE_MARGIN = 0.01  # release the object this much above where it would rest
_PICKS = ("pick", "pick-from")
_PLACES = ("place-on", "place-on-roomy", "place-in", "stack")


def _wrap_half_pi(a: float) -> float:
    """A parallel gripper is symmetric: yaw and yaw + pi are the same grasp; keep |yaw| <= pi/2."""
    return float((a + np.pi / 2) % np.pi - np.pi / 2)


def grasp_pose(otype: ObjectType, position: np.ndarray, quat_xyzw: np.ndarray, turn: float = 0.0) -> P.Pose:
    """The grip-site pose that grasps an object of this type at a perceived pose.

    ``turn`` rotates the whole grasp (offset and yaw) about the object's vertical axis: for round
    objects any turn is the same grasp of another part of the rim.
    """
    g = otype.grasp
    yaw = g.yaw + turn + (yaw_of(quat_xyzw) if g.align_to_object else 0.0)
    c, s = np.cos(turn), np.sin(turn)
    off = np.asarray(g.offset, float)
    off = np.array([c * off[0] - s * off[1], s * off[0] + c * off[1], off[2]])
    return P.top_down_pose(np.asarray(position, float) + off, _wrap_half_pi(yaw))


@dataclass(frozen=True)
class Obstacle:
    """Something the hand must not sweep into: a disc (``half_size`` None) or a yawed box in xy,
    reaching up to ``top`` (world z)."""

    centre: np.ndarray
    radius: float
    top: float
    half_size: tuple[float, float] | None = None
    yaw: float = 0.0

    def distance(self, p: np.ndarray) -> float:
        d = np.asarray(p, float)[:2] - np.asarray(self.centre, float)[:2]
        if self.half_size is None:
            return float(np.linalg.norm(d)) - self.radius
        c, s = np.cos(-self.yaw), np.sin(-self.yaw)
        local = np.abs(np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])) - np.asarray(self.half_size)
        outside = float(np.linalg.norm(np.maximum(local, 0.0)))
        return outside if outside > 0 else float(np.max(local))


def hand_clearance(grasp: P.Pose, obstacles: Sequence[Obstacle], hand: HandModel) -> float:
    """Smallest xy gap between the hand's footprint (a segment along the finger axis, sampled) and
    the obstacles that reach up to the hand (lower ones pass under it)."""
    axis = grasp.rotation.apply([1.0, 0.0, 0.0])[:2]  # fingers separate along the site x axis
    axis = axis / max(float(np.linalg.norm(axis)), 1e-9)
    c = np.asarray(grasp.pos, float)[:2]
    points = [c + t * axis for t in np.linspace(-hand.half_span, hand.half_span, 15)]
    gap = np.inf
    for ob in obstacles:
        if ob.top < float(grasp.pos[2]) + hand.pass_over:
            continue
        gap = min(gap, min(ob.distance(q) for q in points) - hand.half_width)
    return float(gap)


def reachable(pos: np.ndarray, hand: HandModel) -> bool:
    """Whether a top-down hand pose is inside the arm's comfortable reach (FACTS: beyond x ~ 0.06
    with the hand vertical, joint 4 hits its limit and the controller stalls)."""
    return bool(hand.reach_x[0] <= pos[0] <= hand.reach_x[1] and abs(pos[1]) <= hand.reach_y)


def choose_grasp(otype: ObjectType, position: np.ndarray, quat_xyzw: np.ndarray,
                 obstacles: Sequence[Obstacle], hand: HandModel,
                 place_xy: np.ndarray | None = None) -> tuple[P.Pose, float]:
    """Pick among the type's grasp candidates (in its preference order) the first that is feasible:
    the hand's footprint clears every other perceived object, and both the grasp and — when the
    destination is known — the place hand pose are within reach. Else the least bad candidate.
    Returns (pose, clearance)."""
    turns = otype.grasp.turns if otype.grasp.turns else (0.0,)
    best: tuple[tuple[bool, float], P.Pose, float] | None = None
    for turn in turns:
        pose = grasp_pose(otype, position, quat_xyzw, turn)
        gap = hand_clearance(pose, obstacles, hand)
        reach = reachable(pose.pos, hand)
        if place_xy is not None:  # the hand keeps its offset from the object's origin while carrying
            grip_minus_obj = np.asarray(pose.pos, float)[:2] - np.asarray(position, float)[:2]
            reach = reach and reachable(np.asarray(place_xy, float) + grip_minus_obj, hand)
        if reach and gap >= hand.min_gap:
            return pose, gap
        score = (reach, gap)
        if best is None or score > best[0]:
            best = (score, pose, gap)
    assert best is not None
    return best[1], best[2]


@dataclass
class GroundingLog:
    """What the executor did, step by step (for the run report and the failure reason)."""

    events: list[str] = field(default_factory=list)
    failed_step: str | None = None
    reason: str | None = None


class PlanGrounder:
    """Turns a plan into one motion (a generator of OSC_POSE actions), re-perceiving per action."""

    def __init__(self, plan: Sequence[PlanStep], table: ObjectTable, clearance: P.Clearance | None = None):
        self.plan = list(plan)
        self.table = table
        self.clearance = clearance or P.Clearance()
        self.log = GroundingLog()
        self._held: str | None = None
        self._in_hand: np.ndarray | None = None  # object origin minus grip site, while held
        self._grasp_quat: np.ndarray | None = None
        self._cursor = 0  # index of the plan step being executed

    def _scene(self, ctx: P.MotionContext) -> SceneModel:
        obs = ctx.obs
        return build_scene(obs.perception, obs.articulation, obs.robot_state, self.table)

    def motion(self, ctx: P.MotionContext) -> P.Motion:
        for i, step in enumerate(self.plan):
            self._cursor = i
            if step.action in _PICKS:
                ok = yield from self._pick(ctx, step)
            elif step.action in _PLACES:
                ok = yield from self._place(ctx, step)
            else:  # the domain and this table must agree; a new action needs a grounding here
                ok = False
                self.log.reason = f"no grounding for action {step.action!r}"
            self.log.events.append(f"{step} -> {'ok' if ok else 'failed'}")
            if not ok:
                self.log.failed_step = str(step)
                self.log.reason = self.log.reason or f"{step} failed: {'; '.join(ctx.log[-2:]) or 'unknown'}"
                return False
        return True

    def _pick(self, ctx: P.MotionContext, step: PlanStep) -> P.Motion:
        obj = step.args[0]
        pose = ctx.obs.perception.get(obj)
        otype = self.table.object_type(obj)
        if pose is None or otype is None:
            self.log.reason = f"{obj} is no longer perceived"
            return False
        spec = self.table.objects[otype]
        place_xy = self._next_place_xy(ctx, obj)
        grasp, gap = choose_grasp(spec, pose.position, pose.quaternion, self._obstacles(ctx, obj),
                                  self.table.hand, place_xy)
        self.log.events.append(f"grasp {obj} at {np.round(grasp.pos, 3).tolist()} (hand clearance {gap:.3f} m)")
        clearance = P.Clearance(approach=spec.grasp.approach_height, lift=spec.grasp.lift_height,
                                safe_z=self.clearance.safe_z, release=self.clearance.release)
        if ctx.eef.pos[2] < clearance.safe_z - 0.03:
            # Leave wherever the hand is (perhaps in front of a drawer another policy just opened)
            # straight up first: a sideways move at that height is what pushes fixtures around.
            yield from P.lift_to(ctx, clearance.safe_z)
        # Cross to above the grasp at the safe height and turn the wrist there: the hand's 21 cm
        # span sweeping low is what knocks objects and pushes open drawers shut. Then descend.
        high = max(clearance.safe_z, float(ctx.eef.pos[2]))
        yield from P.move_to(ctx, P.Pose(np.array([grasp.pos[0], grasp.pos[1], high]), grasp.quat),
                             pos_tol=0.015, rot_tol=0.1, max_steps=160)
        held = yield from P.approach_and_grasp(ctx, grasp, clearance)
        if not held:
            self.log.reason = f"grasp of {obj} closed on nothing (perceived at {np.round(pose.position, 3).tolist()})"
            return False
        yield from P.lift_to(ctx, grasp.pos[2] + clearance.lift, speed=0.7)
        if ctx.opening < 0.002:
            self.log.reason = f"{obj} slipped out of the hand while lifting"
            return False
        now = ctx.obs.perception.get(obj)
        self._held = obj
        self._grasp_quat = grasp.quat
        lifted = np.asarray(now.position if now is not None else pose.position, float)
        self._in_hand = lifted - ctx.eef.pos
        return True

    def _next_place_xy(self, ctx: P.MotionContext, obj: str) -> np.ndarray | None:
        """Where the plan will put ``obj`` next (xy), so the grasp can be chosen to reach it there."""
        for step in self.plan[self._cursor + 1:]:
            if step.action in _PLACES and step.args[0] == obj:
                found = self._target_surface(self._scene(ctx), ctx, obj, step.args[1], step.action)
                return None if found is None else found[0]
        return None

    def _obstacles(self, ctx: P.MotionContext, obj: str) -> list[Obstacle]:
        """Every other perceived object as a disc with a top (known types: their size; unknown: the
        hand model's conservative default, tall), and every open drawer as a box."""
        out = []
        for name, pose in ctx.obs.perception.items():
            if name == obj or self.table.fixture_type(name):
                continue
            otype = self.table.object_type(name)
            p = np.asarray(pose.position, float)
            if otype:
                spec = self.table.objects[otype]
                out.append(Obstacle(p, spec.footprint_radius, float(p[2]) + spec.height))
            else:
                out.append(Obstacle(p, self.table.hand.unknown_radius, float(p[2]) + self.table.hand.unknown_height))
        # An open drawer sticks out of its cabinet into the workspace: its box is an obstacle.
        scene = self._scene(ctx)
        for ref in scene.regions.values():
            if ref.spec.joint is not None and ("is-open", ref.name) in scene.facts:
                margin = self.table.hand.drawer_margin
                out.append(Obstacle(ref.centre, 0.0, float(ref.centre[2]) + self.table.hand.drawer_wall,
                                    (ref.spec.half_size[0] + margin, ref.spec.half_size[1] + margin), ref.yaw))
        return out

    def _place(self, ctx: P.MotionContext, step: PlanStep) -> P.Motion:
        obj, target = step.args[0], step.args[1]
        if self._held != obj or self._in_hand is None or self._grasp_quat is None:
            self.log.reason = f"asked to place {obj} while holding {self._held}"
            return False
        scene = self._scene(ctx)
        found = self._target_surface(scene, ctx, obj, target, step.action)
        if found is None:
            self.log.reason = f"target {target} is no longer perceived"
            return False
        xy, surface_z = found
        otype = self.table.objects[self.table.object_type(obj) or ""]
        obj_goal = np.array([xy[0], xy[1], surface_z + otype.place.rest_height + PLACE_MARGIN])
        hand = P.Pose(obj_goal - self._in_hand, self._grasp_quat)
        self.log.events.append(f"place {obj} at {np.round(obj_goal, 3).tolist()} "
                               f"(hand {np.round(hand.pos, 3).tolist()}, in-hand {np.round(self._in_hand, 3).tolist()})")
        yield from P.place(ctx, hand, self.clearance)
        yield from P.lift_to(ctx, max(ctx.eef.pos[2], self.clearance.safe_z - 0.05))
        self._held = None
        self._in_hand = None
        return True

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
