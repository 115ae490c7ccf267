"""The privileged scripted expert: solves LIBERO skills from the simulator's *true* state.

It exists only to generate demonstrations (behaviour cloning) and to measure what the motion
primitives can do. It reads ``session.ground_truth()`` — true poses and the MuJoCo model — which no
agent-facing policy may see, so it is deliberately **not** in ``policies.registry`` and no tool can
load it.

    expert = PrivilegedExpert(session)
    expert.check(subtask, obs); expert.reset(subtask, obs)
    while (a := expert.act(obs)) is not None: obs = session.step(a)

Skills: pick_place_on / pick_place_in (rim grasps for bowls and plates, top-down grasps across
the thinnest side for small objects, high grasps for tall ones), open / close (slide-joint drawers,
e.g. LIBERO's wooden cabinet; hinged doors such as LIBERO's microwave by pushing the door round
its hinge — closing, and opening a door already ajar), turn_on / turn_off (the flat stove's knob).
Pulling a closed door open is not scripted: ``check`` says so (OutOfCompetence) before any step.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from core.errors import OutOfCompetence
from lab.expert.grasps import carry_height, escape_shift, grasp_for
from lab.expert.placing import place_point
from lab.expert.scene import Articulation, SceneTruth
from policies import primitives as P
from policies.port import Policy
from policies.primitives_door import swing_door
from sim.port import SimSession
from sim.subtasks import Subtask
from sim.types import Observation

EXPERT_NAME = "privileged_expert"
CLOSED_MARGIN = 0.001  # m past the closed end; LIBERO's Close is joint > 0.0
SIDEWAYS = 0.1  # m: about half the cabinet drawer's front (22 cm wide)
# m: a drawer front whose push start is lower than this over the surface below is pushed by a low hand
# (P.low_push_quat). An upright hand closes fronts 9.9 cm over the table (libero_goal's middle drawer),
# not 4.6 cm (the white cabinet's bottom drawer, 0 of 25 dev episodes).
LOW_FRONT = 0.07
# Bumped when a skill's scripted motion changes, so that demos cached from the old motion are not
# reused (lab.train.trainers.demo_cache_path, lab.train.libero_demos.is_current). close 2: a drawer
# close comes out along the opening before crossing to the front, and ends once the drawer is closed.
# close 3: a front near the table is pushed by a low hand (LOW_FRONT); open 2 (and close 3): a handle
# is taken with the half-turn of the hand nearer the default one (P.handle_quat).
# Every skill 2 more (stall end): a servo ends once the hand has stopped (STALL_WINDOW).
MOTION_REVISIONS: dict[str, int] = {"close": 5, "open": 4, "pick_place_on": 3, "pick_place_in": 3,
                                    "turn_on": 3, "turn_off": 3}
# Actions after which a servo whose hand has stopped ends (policies/primitives.py MotionContext). Run
# to its timeout, a blocked servo (the palm on a bottle's cap, a full drawer at its stop) held the hand
# still for up to 150 actions; a clone cannot tell the first of those identical states from the last,
# so it stood there to the step cap. bc_libero trained on such demos (dev states 0-14) solved 0 of 2
# held-out dev episodes (states 15-16) on 15 of the 20 LIBERO tasks whose demos held the open hand
# still for 15+ actions, and on none of the other 20. Three actions are within the gripper labels'
# lead (LiberoTrainConfig.gripper_lead): the close is the label from the first still state on. Not yet
# caught: a hand blocked in one direction that still drifts in another (the palm on a bottle's cap while
# the servo closes a millimetre of xy error, 0.3-0.5 mm per action for about 14 actions).
STALL_WINDOW = 3


class PrivilegedExpert(Policy):
    """Scripted expert over ground truth. Implements the Policy port but is never registered."""

    name = EXPERT_NAME

    def __init__(self, session: SimSession, *, clearance: P.Clearance | None = None):
        self.session = session
        self.clearance = clearance or P.Clearance()
        self._exec: P.MotionExecutor | None = None
        self.ctx: P.MotionContext | None = None

    def _truth(self) -> SceneTruth:
        return SceneTruth(self.session.ground_truth())

    # ----- the port -------------------------------------------------------------------------------

    def check(self, subtask: Subtask, obs: Observation) -> None:
        truth = self._truth()
        if subtask.skill in ("pick_place_on", "pick_place_in"):
            if not truth.has_body(subtask.obj):
                raise OutOfCompetence(f"no object {subtask.obj!r} in this scene")
            if subtask.target is None or not (truth.has_body(subtask.target) or truth.has_site(subtask.target)):
                raise OutOfCompetence(f"no target {subtask.target!r} in this scene")
        elif subtask.skill in ("open", "close"):
            art = truth.articulation_for(subtask.obj)
            if art is None:
                raise OutOfCompetence(f"no drawer or door joint found for {subtask.obj!r}")
            if art.kind != "drawer" and subtask.skill == "open" and art.qpos > art.lo + 0.5 * (art.hi - art.lo):
                # A (nearly) closed door can only be opened by pulling its handle, which is not scripted:
                # pushing works only from the door's outer side, the side a closed door hides.
                raise OutOfCompetence(f"the scripted expert does not pull hinged doors open ({art.joint})")
        elif subtask.skill in ("turn_on", "turn_off"):
            if truth.knob_for(subtask.obj) is None:
                raise OutOfCompetence(f"no knob joint found for {subtask.obj!r}")

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        self.check(subtask, obs)
        self.ctx = P.MotionContext(obs, stall_window=STALL_WINDOW)
        plan: Callable[[P.MotionContext], P.Motion] = {
            "pick_place_on": lambda c: self._pick_place(c, subtask, inside=False),
            "pick_place_in": lambda c: self._pick_place(c, subtask, inside=True),
            "open": lambda c: self._articulate(c, subtask, opening=True),
            "close": lambda c: self._articulate(c, subtask, opening=False),
            "turn_on": lambda c: self._knob(c, subtask, on=True),
            "turn_off": lambda c: self._knob(c, subtask, on=False),
        }[subtask.skill]
        self._exec = P.MotionExecutor(self.ctx, plan(self.ctx))

    def act(self, obs: Observation) -> np.ndarray | None:
        if self._exec is None:
            raise RuntimeError("reset() the expert before act()")
        return self._exec.act(obs)

    @property
    def log(self) -> Sequence[str]:
        return self.ctx.log if self.ctx else ()

    # ----- skills ---------------------------------------------------------------------------------

    def _pick_place(self, ctx: P.MotionContext, st: Subtask, inside: bool) -> P.Motion:
        """Grasp with an object-specific grasp, carry at the safe height, set it on/in the target."""
        from dataclasses import replace


        yield from P.ensure_upright(ctx)
        truth = self._truth()
        grasp = grasp_for(truth, st.obj)
        carry = replace(self.clearance,
                        safe_z=carry_height(truth, st.obj, float(grasp.pose.pos[2]), self.clearance.safe_z))
        origin = truth.body_pos(st.obj)
        # How high the object's origin sits above the surface it rests on (kept when placing).
        rest_height = origin[2] - truth.ray_down(origin + [0, 0, 0.005], exclude_body=st.obj)
        held = yield from P.approach_and_grasp(ctx, grasp.pose, self.clearance)
        if not held:
            return False
        slide = escape_shift(self._truth(), st.obj, grasp.pose, grasp.yaw)
        if np.any(slide):
            ctx.log.append(f"sliding {np.round(slide, 3).tolist()} before lifting: the lift column is blocked")
            yield from P.move_to(ctx, ctx.eef.at(ctx.eef.pos + [slide[0], slide[1], 0.008]), pos_tol=0.01,
                                 rot_tol=0.15, max_steps=60, speed=0.5)
        yield from P.lift_to(ctx, grasp.pose.pos[2] + self.clearance.lift, speed=0.7)
        truth = self._truth()
        obj_now = truth.body_pos(st.obj)
        offset = obj_now - ctx.eef.pos  # object origin relative to the grip site, while held
        assert st.target is not None
        spot = place_point(truth, st.target, st.obj, ctx.eef.pos, grasp.yaw, inside=inside)
        if spot.drop > 0:
            ctx.log.append(f"releasing {spot.drop:.2f} m above resting: the hand does not fit lower")
        obj_z = spot.surface_z + rest_height + 0.01 + spot.drop
        quat = grasp.pose.quat
        if spot.turn:  # turn the hand (and what it holds) about the vertical so the object fits the region
            ctx.log.append(f"turning the hand {spot.turn:+.2f} rad on the way: the object fits the region so")
            turn = Rotation.from_euler("z", spot.turn)
            offset = turn.apply(offset)
            quat = (turn * Rotation.from_quat(quat)).as_quat()
        hand = P.Pose(np.array([spot.xy[0] - offset[0], spot.xy[1] - offset[1], obj_z - offset[2]]), quat)
        if spot.clear_z > carry.safe_z:  # walls around the target (a basket's) above the transport height
            carry = replace(carry, safe_z=min(1.22, spot.clear_z))
        if carry.safe_z > self.clearance.safe_z:
            ctx.log.append(f"carrying at z {carry.safe_z:.3f}: walls around the start rise above the default")
            yield from P.lift_to(ctx, carry.safe_z, speed=0.7)
        yield from P.place(ctx, hand, carry)
        yield from P.lift_to(ctx, max(ctx.eef.pos[2], self.clearance.safe_z - 0.05))
        return True

    def _articulate(self, ctx: P.MotionContext, st: Subtask, opening: bool) -> P.Motion:
        truth = self._truth()
        art = truth.articulation_for(st.obj)
        assert art is not None
        if art.kind == "drawer":
            handle = P.Pose(art.handle_pos, P.handle_quat(float(np.arctan2(-art.open_dir[1], -art.open_dir[0]))))
            if opening:
                travel = max(0.0, art.open_travel - 0.0)
                ok = yield from P.pull_handle(ctx, handle, art.open_dir, travel)
            else:
                return (yield from self._close_drawer(ctx, art, handle))
            yield from P.lift_to(ctx, max(ctx.eef.pos[2], 1.1))
            return ok
        if art.kind == "door":
            return (yield from self._door(ctx, art, opening))
        raise OutOfCompetence(f"no motion for articulation kind {art.kind!r}")

    def _close_drawer(self, ctx: P.MotionContext, art: Articulation, handle: P.Pose,
                      standoff: float = 0.06, above: float = 0.08) -> P.Motion:
        """Push the drawer front at handle height, from outside, back to its closed place; stop once
        it is closed (the demo ends there, as a run does at success).

        A hand that starts off to the side of the drawer (more than ``SIDEWAYS``) first moves out along
        the opening direction, at its height, until level with the push start; then it goes to 8 cm
        over the start and down to it. Going straight there from LIBERO's default start (beside the
        open libero_goal drawer's front) the hand caught the front's edge and pushed there; the clone
        did so from the most open starts (close top 3/5). A hand in line with the drawer (lh05) goes
        straight: moving out first, it came down on the ketchup standing in front (clone 8/10, was
        10/10). At 3 cm over the start the clone, a centimetre low, caught the side wall (0/10).
        Ending at the close instead of pushing on to the step cap, backing off and lifting keeps
        lift labels out of the push: the clone lifted mid-push where the states resembled the
        backed-off hand of those demos (close middle 3/5)."""
        d = -art.open_dir / np.linalg.norm(art.open_dir)
        contact = handle.at(art.handle_pos - art.open_dir * 0.005)
        start = contact.at(contact.pos - d * standoff)
        if start.pos[2] - self._truth().ray_down(start.pos) < LOW_FRONT:
            low = P.low_push_quat(d)
            contact, start = P.Pose(contact.pos, low), P.Pose(start.pos, low)
        hand = ctx.eef.pos
        out = float(np.dot(start.pos - hand, -d))  # how far the start lies out along the opening
        side = start.pos - hand - (-d) * out
        path = [start.at(start.pos + [0, 0, above]), start]
        if out > 0.02 and float(np.linalg.norm(side[:2])) > SIDEWAYS:
            path.insert(0, contact.at(hand - d * out + [0, 0, max(0.0, start.pos[2] + above - hand[2])]))
        yield from P.set_gripper(ctx, close=True, steps=6)
        yield from P.move_through(ctx, path, max_steps_each=150)
        end = contact.at(contact.pos + d * (art.closed_travel + 0.02))
        for _ in range(120):
            if self._joint(art.joint) > CLOSED_MARGIN:
                return True
            yield ctx.action(end, 0.6)
        return self._joint(art.joint) > CLOSED_MARGIN

    def _joint(self, name: str) -> float:
        truth = self._truth()
        return float(truth.data.qpos[truth.model.joint(name).qposadr[0]])

    def _door(self, ctx: P.MotionContext, art: Articulation, opening: bool) -> P.Motion:
        """Swing a hinged door (LIBERO's microwave) by pushing its plate round the hinge.

        Closing pushes the outer face toward the closed stop (LIBERO's Close needs the joint within
        5 mm rad of it, so the arc goes 0.1 rad past); opening further pushes from the inner face,
        which only an already ajar door offers.
        """

        k = art.axis / np.linalg.norm(art.axis)
        plate, top = _door_plate(self._truth(), art)
        radial = plate - art.axis_pos
        radial = radial - k * float(np.dot(radial, k))
        tangent = np.cross(k, radial / np.linalg.norm(radial))  # where the plate goes as qpos grows
        # LIBERO's doors are closed at the joint's upper end (microwave: range [-2.094, 0], 0 closed).
        if opening:
            angle, push = -((art.qpos - art.lo) * 0.85), -tangent
        else:
            angle, push = (art.hi - art.qpos) + 0.1, tangent
        # Push the plate half way out from the hinge (the handle bar, near the free edge, is out of
        # reach for a vertical hand when the door is wide open): fingertips 2.6 cm off the plate's
        # mid-plane (its 1.2 cm half thickness, half a closed finger pair, 4 mm), 3 cm below its top.
        contact = plate - push * 0.026
        contact[2] = top - 0.03
        ctx.log.append(f"door: contact {np.round(contact, 3).tolist()} push {np.round(push, 2).tolist()} "
                       f"angle {angle:.2f}")
        ok = yield from swing_door(ctx, art.axis_pos, k, contact, push, angle, clear_z=top + 0.06)
        return ok

    def _knob(self, ctx: P.MotionContext, st: Subtask, on: bool) -> P.Motion:
        yield from P.ensure_upright(ctx)
        truth = self._truth()
        knob = truth.knob_for(st.obj)
        assert knob is not None
        q = knob.qpos
        # Turn on: counter-clockwise past 0.5 rad; turn off: clockwise down onto the lower stop.
        angle = (0.95 - q) if on else -(q + 0.35)
        grasp = P.top_down_pose(knob.grasp_pos, yaw=knob.yaw)
        ok = yield from P.turn_knob(ctx, grasp, angle)
        return ok


def _door_plate(truth: SceneTruth, art: Articulation) -> tuple[np.ndarray, float]:
    """(centre of the door's plate, world z of the door's top): the plate is the door body's largest
    collision geom; the top is the highest point of any of its collision geoms."""
    body = int(truth.model.jnt_bodyid[truth.model.joint(art.joint).id])
    geoms = [g for g in range(truth.model.ngeom) if int(truth.model.geom_bodyid[g]) == body and truth.collides(g)]
    if not geoms:
        return art.handle_pos.copy(), float(art.handle_pos[2] + 0.1)
    plate = max(geoms, key=lambda g: float(np.prod(truth.model.geom_size[g][:3] + 1e-3)))
    top = max(truth.geom_aabb(g)[1][2] for g in geoms)
    return truth.at(truth.data.geom_xpos[plate]), float(top)
