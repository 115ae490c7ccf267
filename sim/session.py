"""``LiberoSession``: one LIBERO episode (robosuite 1.4, OSC_POSE) behind the ``sim.port.SimSession`` port.

The env is built without camera observations — LIBERO would otherwise render two cameras on every
step (~90 ms per frame on this CPU) — and images are drawn only in ``observe(cameras=...)`` by
``sim.rendering.FastRenderer`` on the env's own model and data.

Determinism: LIBERO's placement samplers draw from NumPy's global generator, so ``reset(seed)``
seeds it for the duration of the reset and restores the caller's state afterwards; perturbations
and perception noise (sim/perception.py) use generators derived from the same seed. Same
seed → same poses, bit for bit.
"""

from __future__ import annotations

import contextlib
import io
import uuid
from collections.abc import Mapping
from typing import Any

import numpy as np

from core import phases
from core.errors import InvalidInput, InvalidState, SimulationError
from core.paths import validate_name
from sim import goals, perturbations, regions
from sim.frame import base_offset
from sim.libero_setup import ensure_libero
from sim.perception import Kinematics, PerceivedScene, ShapeSensor, small_rotation_xyzw, state_ranges, xyzw
from sim.port import ACTION_DIM
from sim.rendering import CAMERA_ALIASES, FastRenderer, validate_size
from sim.scene_pool import BuiltScene, ScenePool
from sim.soft_reset import restore_fixture_frames, seat_closed_drawers
from sim.suites import LIBERO_SUITES
from sim.suites import init_states as task_init_states
from sim.types import (
    ROBOT_STATE_DIM,
    GoalStatus,
    ObjectPose,
    Observation,
    Perturbation,
    PredicateStatus,
    SceneNames,
    TaskSpec,
)

SETTLE_STEPS = 10  # no-op steps after a reset: objects placed ~cm above their support drop onto it
GRIP_SITE = "gripper0_grip_site"  # the controlled point; robot0_eef_quat is the hand body, 90° off
_SETTLE_ACTION = np.array([0, 0, 0, 0, 0, 0, -1.0])  # hold pose, keep the gripper open
# Salts that separate the generators derived from one episode seed.
_SALT_PERTURB, _SALT_PERCEPTION, _SALT_IMAGE, _SALT_SHAPE, _SALT_FILM = 1, 2, 3, 4, 5


def _validate_seed(seed: Any, field: str = "seed") -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0 or seed >= 2**32:
        raise InvalidInput(f"{field} must be an integer in [0, 2**32), got {seed!r}", field=field)
    return int(seed)


class LiberoSession:
    """A live LIBERO episode. Create with ``create_session``; call ``close()`` to free ~2 GB."""

    def __init__(self, task: TaskSpec, scene: BuiltScene, seed: int, perturbation: Perturbation | None,
                 session_id: str, init_states: np.ndarray | None, pool: ScenePool | None = None) -> None:
        self.session_id = session_id
        self.task = task
        self.seed = seed
        self.perturbation = perturbation
        self._scene: BuiltScene | None = scene
        self._pool = pool  # where the scene goes when the session ends (None: it is closed)
        self._wrapper = scene.env
        self._env = scene.env.env
        self._init_states = init_states
        self._model = self._env.sim.model._model
        self._data = self._env.sim.data._data
        self._snapshot = scene.snapshot
        self._renderer = scene.renderer
        self._stages = [list(s) for s in task.stages]
        for stage in self._stages:  # fail at creation, not mid-episode, on a bad stage predicate
            for p in stage:
                goals.parse_predicate(p)
        self._grip_site = self._model.site(GRIP_SITE).id
        robot = self._env.robots[0]
        self._arm_qpos = list(robot._ref_joint_pos_indexes)
        self._finger_qpos = list(robot._ref_gripper_joint_pos_indexes)
        self._bodies = {name: self._model.body(obj.root_body).id
                        for name, obj in {**self._env.objects_dict, **self._env.fixtures_dict}.items()}
        self._articulated = self._articulated_joints()
        # the names regions go by outside the simulator (sim/regions.py): workspace zones neutral
        self._public = regions.public_names(self._env.parsed_problem["regions"])
        self._site = {pub: site for site, pub in self._public.items()}
        # every perceived body has a box, fixtures too: a support or container the planner has never
        # modelled (a microwave's top) is described by its shape like an unknown object
        self._shapes = ShapeSensor(self._model, self._bodies)
        self._table = _table_body(self._model, getattr(self._env, "workspace_name", ""))
        self._table_shape = ShapeSensor(self._model, {"table": self._table}) if self._table is not None else None
        self._offset = np.zeros(3)  # world -> the reported frame (sim/frame.py); set by every reset
        self._step = 0
        self._latched = 0
        self._held_at: int | None = None
        self._closed = False
        self._init_state: int | None = None
        self._rng_perception = np.random.default_rng([seed, _SALT_PERCEPTION])
        self._rng_shape = np.random.default_rng([seed, _SALT_SHAPE])
        self._rng_image = np.random.default_rng([seed, _SALT_IMAGE])
        self._rng_film = np.random.default_rng([seed, _SALT_FILM])

    # ----- the port -------------------------------------------------------------------------------

    @property
    def instruction(self) -> str:
        """The instruction as the agent is given it (paraphrased under a language perturbation)."""
        return perturbations.instruction_for(self.task.instruction, self.perturbation, self.seed)

    @property
    def step_count(self) -> int:
        return self._step

    @property
    def n_init_states(self) -> int:
        return 0 if self._init_states is None else len(self._init_states)

    def reset(self, seed: int | None = None, init_state: int | None = None) -> Observation:
        """Place the scene from ``seed`` (or one of LIBERO's fixed initial states), apply the
        perturbation, let objects settle, and return the first observation (step 0)."""
        self._check_open()
        seed = self.seed if seed is None else _validate_seed(seed)
        init_state = self._validate_init_state(init_state)
        self.seed = seed
        self._init_state = init_state
        gripper = self._env.robots[0].gripper
        # robosuite keeps the gripper's integrated command across soft resets (a hard reset would
        # rebuild it): zero it, or the same seed and actions would not give the same episode.
        gripper.current_action = np.zeros(gripper.dof)
        restore_fixture_frames(self._env)
        saved = np.random.get_state()
        np.random.seed(seed)
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # LIBERO prints sampler warnings
                self._wrapper.reset()
                if init_state is not None and self._init_states is not None:
                    self._wrapper.set_init_state(self._init_states[init_state])
        except Exception as exc:
            raise SimulationError(f"reset failed for task {self.task.name}: {exc}") from exc
        finally:
            np.random.set_state(saved)
        if self.task.suite not in LIBERO_SUITES:  # sampled scenes (ours, users'): a closed drawer must be openable
            seat_closed_drawers(self._env)
        for model in self._renderer.models():  # same draws for the physics and the render copy
            rng = np.random.default_rng([seed, _SALT_PERTURB])
            perturbations.apply_model(model, self._snapshot, self.perturbation, rng)
        self._env.sim.forward()  # camera and light poses follow the edited model
        self._offset = base_offset(self._model, self._data)
        rng = np.random.default_rng([seed, _SALT_PERTURB, 1])
        perturbations.apply_robot_init(self._env, perturbations.severity_of(self.perturbation, "robot_init"), rng)
        perturbations.apply_layout(self._env, perturbations.severity_of(self.perturbation, "layout"), rng)
        with phases.timed("sim_step"):
            for _ in range(SETTLE_STEPS):
                self._env.step(_SETTLE_ACTION)
        self._step = 0
        self._latched = 0
        self._held_at = None
        self._rng_perception = np.random.default_rng([seed, _SALT_PERCEPTION])
        self._rng_shape = np.random.default_rng([seed, _SALT_SHAPE])
        self._rng_image = np.random.default_rng([seed, _SALT_IMAGE])
        self._rng_film = np.random.default_rng([seed, _SALT_FILM])
        return self.observe()

    def step(self, action: np.ndarray) -> Observation:
        """One 20 Hz control step of an OSC_POSE delta action, clipped to [-1, 1]."""
        self._check_open()
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (ACTION_DIM,) or not np.all(np.isfinite(a)):
            raise InvalidInput(f"action must be {ACTION_DIM} finite floats, got shape {a.shape}", field="action")
        try:
            with phases.timed("sim_step"):
                self._env.step(np.clip(a, -1.0, 1.0))
        except Exception as exc:
            raise SimulationError(f"step failed: {exc}") from exc
        self._step += 1
        if self._stages:
            with phases.timed("goal_check"):
                self._latched = goals.advance_latch(self._env, self._stages, self._latched)
        elif self._held_at is None:
            with phases.timed("goal_check"):
                if self._env._check_success():  # LIBERO's done: the BDDL goal holds now
                    self._held_at = self._step
        return self.observe()

    @property
    def goal_first_held_at(self) -> int | None:
        """The first step after which the task's whole goal held (LIBERO's ``done``; a staged task's
        stages are latched instead, and this stays None)."""
        return self._held_at

    def observe(self, cameras: tuple[str, ...] = (), size: int = 128) -> Observation:
        """Robot state, perception and articulation estimates; images only for the cameras asked."""
        self._check_open()
        if isinstance(cameras, str):
            cameras = (cameras,)
        images: dict[str, np.ndarray] = {}
        if cameras:
            size = validate_size(size)
            for cam in cameras:
                images[cam] = self._camera_image(cam, size, self._rng_image)
        with phases.timed("perception"):
            return Observation(step=self._step, robot_state=self.robot_state(), perception=self._perception(),
                               images=images, articulation=self._articulation())

    def film_frame(self, camera: str, size: int) -> Observation:
        """A frame for a film (SimSession.film_frame): no perception, the film's own image noise."""
        self._check_open()
        img = self._camera_image(camera, validate_size(size), self._rng_film)
        return Observation(step=self._step, robot_state=self.robot_state(), perception={}, images={camera: img},
                           articulation={})

    def _camera_image(self, camera: str, size: int, rng: np.random.Generator) -> np.ndarray:
        """``camera``'s frame now, with the sensor noise of the perturbation drawn from ``rng``."""
        with phases.timed("render"):
            img = self._renderer.render(self._data, camera, size)
        return perturbations.noisy_image(img, perturbations.severity_of(self.perturbation, "sensor_noise"), rng)

    def goal_status(self) -> GoalStatus:
        self._check_open()
        with phases.timed("goal_check"):
            self._refresh()
            if self._stages:
                self._latched = goals.advance_latch(self._env, self._stages, self._latched)
            return goals.goal_status(self._env, self._stages, self._latched)

    def evaluate(self, predicates: list[str]) -> list[PredicateStatus]:
        """Truth of arbitrary BDDL-style predicates, e.g. '(Open wooden_cabinet_1_top_region)', over the
        names this session reports (a workspace zone by its public name; the task file's own name of
        it is understood too, for the evaluator's goal predicates)."""
        self._check_open()
        if isinstance(predicates, str):
            predicates = [predicates]
        with phases.timed("goal_check"):
            parsed = [goals.parse_predicate(p) for p in predicates]  # validate all before evaluating any
            known = self._env.object_states_dict
            for state in parsed:
                for arg in state[1:]:
                    if self._site.get(arg, arg) not in known:  # the choices listed are the public names
                        raise goals.UnknownObject(
                            arg, sorted(self._public.get(k, k) for k in known), field="predicates"
                        )
            self._refresh()
            return [PredicateStatus(goals.format_predicate(s),
                                    goals.check(self._env, [s[0], *(self._site.get(a, a) for a in s[1:])]))
                    for s in parsed]

    def object_names(self) -> list[str]:
        """Movable objects and fixtures of the task (the names perception reports)."""
        return list(self._bodies)

    def scene_names(self) -> SceneNames:
        """What each name is: LIBERO's objects (movable), fixtures and sites (regions, with their parent),
        and the objects and fixtures with a slide or hinge joint (articulated). Regions go by the names this
        session reports (region_names: a workspace zone by its neutral name), the names a subtask's
        target is checked against."""
        objects = {**self._env.objects_dict, **self._env.fixtures_dict}
        articulated = frozenset(name for name, obj in objects.items()
                                if any(j in self._articulated for j in getattr(obj, "joints", []) or []))
        return SceneNames(tuple(self._env.objects_dict), tuple(self._env.fixtures_dict),
                          {self._public.get(name, name): site.parent_name
                           for name, site in self._env.object_sites_dict.items()},
                          articulated)

    def region_names(self) -> list[str]:
        """Named regions usable as predicate targets: a fixture's own (wooden_cabinet_1_top_region) or a
        workspace zone's neutral name (kitchen_table_zone_3), never the task file's name of a zone."""
        return [self._public.get(n, n) for n in self._env.object_sites_dict]

    def region_aliases(self) -> dict[str, str]:
        """The task file's name of each region -> the name this session reports. Privileged, like
        ``ground_truth``: for the evaluator and benchmarks that read the task's goal; no tool returns it."""
        return {site: self._public.get(site, site) for site in self._env.object_sites_dict}

    def articulation_model(self) -> dict[str, dict[str, list[float]]]:
        """Each articulated joint's state ranges from its fixture's own model (perception.state_ranges):
        what "open" or "on" means for that drawer, door or knob — the same for every task, not a goal."""
        return state_ranges({**self._env.objects_dict, **self._env.fixtures_dict}.values(), self._articulated)

    def articulation_geometry(self) -> dict[str, dict[str, Any]]:
        """Each articulated joint's kinematics from its fixture's own model, as a kinematic model (URDF)
        states it: ``kind`` (slide or hinge), ``axis`` (world unit vector, at the current pose) and
        ``limits`` (the joint's range). With the state ranges this says where a drawer goes when opened."""
        self._check_open()
        out: dict[str, dict[str, Any]] = {}
        for j in self._articulated:
            jid = self._model.joint(j).id
            out[j] = {"kind": "slide" if self._model.jnt_type[jid] == 2 else "hinge",
                      "axis": [float(v) for v in self._data.xaxis[jid]],
                      "limits": [float(v) for v in self._model.jnt_range[jid]]}
        return out

    def table(self) -> ObjectPose | None:
        """The table the scene is set on (LIBERO's workspace), as perception sees it: its origin and box,
        with the session's pose noise. What "the centre of the table" is measured from."""
        self._check_open()
        if self._table is None or self._table_shape is None:
            return None
        pos_std, _, _ = perturbations.pose_noise(self.perturbation)
        name = getattr(self._env, "workspace_name", "") or "table"
        pose = ObjectPose(name, self._data.xpos[self._table] + self._offset, np.array([0.0, 0.0, 0.0, 1.0]))
        if pos_std > 0:
            pose.position = pose.position + self._rng_perception.normal(scale=pos_std, size=3)
        pose.box = self._table_shape.read(self._data, "table", pos_std, self._rng_shape)
        return pose

    def region_positions(self) -> dict[str, np.ndarray]:
        """Where each named region is (its site centre, reported frame): the scene's map of named places,
        as a semantic map would give it — table zones, drawer interiors, fixture tops."""
        self._check_open()
        out = {}
        for name in self._env.object_sites_dict:
            try:
                out[self._public.get(name, name)] = self._data.site_xpos[self._model.site(name).id] + self._offset
            except KeyError:  # a region LIBERO names but MuJoCo compiled away
                continue
        return out

    def ground_truth(self) -> dict[str, Any]:
        """Privileged simulator state for the scripted expert and tests only — no tool returns it.

        Keys: ``object_poses`` (true poses), ``joint_qpos`` (articulated joints by name),
        ``robot_state``, and handles ``env`` (the robosuite env), ``sim``, ``model``, ``data``.
        After writing to ``data.qpos`` call ``sim.forward()``.
        """
        self._check_open()
        return {
            "object_poses": {n: self._true_pose(n) for n in self._bodies},
            "frame_offset": self._offset.copy(),  # add to raw MuJoCo positions to match everything else
            "joint_qpos": {j: float(self._data.qpos[adr]) for j, adr in self._articulated.items()},
            "robot_state": self.robot_state(),
            "env": self._env,
            "sim": self._env.sim,
            "model": self._model,
            "data": self._data,
        }

    def close(self) -> None:
        """End the session: its scene goes to the pool it came with (sim/scene_pool.py) for the next
        session of the task, or is freed with its GL contexts (~2 GB). Idempotent."""
        if self._closed:
            return
        self._closed = True
        scene, self._scene = self._scene, None
        self._wrapper = self._env = None  # type: ignore[assignment]
        if scene is None:
            return
        if self._pool is not None:
            self._pool.give(scene)
        else:
            scene.close()

    # ----- extras ---------------------------------------------------------------------------------

    def set_perturbation(self, perturbation: Perturbation | None) -> None:
        """Change the perturbation setting; it takes effect at the next ``reset``."""
        self.perturbation = perturbations.validate(perturbation)

    def robot_state(self) -> np.ndarray:
        """16-d: 7 arm joints, grip-site position, grip-site quaternion (x y z w), 2 finger joints."""
        import mujoco

        d, quat = self._data, np.zeros(4)
        mujoco.mju_mat2Quat(quat, d.site_xmat[self._grip_site])
        out = np.concatenate([d.qpos[self._arm_qpos], d.site_xpos[self._grip_site] + self._offset, xyzw(quat),
                              d.qpos[self._finger_qpos]]).astype(float)
        assert out.shape == (ROBOT_STATE_DIM,)
        return out

    def __enter__(self) -> LiberoSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ----- internals ------------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise InvalidState(f"session {self.session_id} is closed")

    def _validate_init_state(self, init_state: Any) -> int | None:
        if init_state is None:
            return None
        if isinstance(init_state, bool) or not isinstance(init_state, (int, np.integer)):
            raise InvalidInput(f"init_state must be an integer, got {init_state!r}", field="init_state")
        if self._init_states is None:
            raise InvalidInput(f"task {self.task.suite}/{self.task.name} has no initial states; reset by seed",
                               field="init_state")
        if not 0 <= init_state < len(self._init_states):
            raise InvalidInput(f"init_state must be in [0, {len(self._init_states)}), got {init_state}",
                               field="init_state")
        return int(init_state)

    def _refresh(self) -> None:
        # Derived quantities (positions, contacts) must match qpos if a caller wrote the state.
        self._env.sim.forward()
        self._env._post_process()

    def _articulated_joints(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for obj in {**self._env.objects_dict, **self._env.fixtures_dict}.values():
            for j in getattr(obj, "joints", []):
                jid = self._model.joint(j).id
                if self._model.jnt_type[jid] in (2, 3):  # slide, hinge (free joints are poses, not articulation)
                    out[j] = int(self._model.jnt_qposadr[jid])
        return out

    def _true_pose(self, name: str) -> ObjectPose:
        b = self._bodies[name]
        return ObjectPose(name, self._data.xpos[b] + self._offset, xyzw(self._data.xquat[b]))

    def _perception(self) -> Mapping[str, ObjectPose]:
        pos_std, rot_std, _ = perturbations.pose_noise(self.perturbation)
        if pos_std <= 0:  # no noise to draw: read each object when asked, from this instant's frames
            return PerceivedScene(self._bodies, Kinematics(self._data), self._shapes, self._offset)
        out = {}  # noisy: every object now, so the draws come in the same order whoever reads what
        for name in self._bodies:
            pose = self._true_pose(name)
            pose.position = pose.position + self._rng_perception.normal(scale=pos_std, size=3)
            pose.quaternion = small_rotation_xyzw(pose.quaternion, rot_std, self._rng_perception)
            pose.box = self._shapes.read(self._data, name, pos_std, self._rng_shape)
            out[name] = pose
        return out

    def _articulation(self) -> dict[str, float]:
        _, _, joint_std = perturbations.pose_noise(self.perturbation)
        out = {}
        for j, adr in self._articulated.items():
            v = float(self._data.qpos[adr])
            if joint_std > 0:
                v += float(self._rng_perception.normal(scale=joint_std))
            out[j] = v
        return out


def _table_body(model: Any, workspace: str) -> int | None:
    """The body of the scene's table: LIBERO names it after the workspace (living_room_table) or, in its
    table arena, ``table``."""
    for name in (workspace, "table"):
        try:
            return int(model.body(name).id) if name else None
        except KeyError:
            continue
    return None


def create_session(task: TaskSpec, seed: int = 0, init_state: int | None = None,
                   perturbation: Perturbation | None = None, session_id: str | None = None,
                   scenes: ScenePool | None = None) -> LiberoSession:
    """Build the env for ``task`` (or take the one a closed session of the task left in ``scenes``) and
    reset it; the session's scene goes back to ``scenes`` when it ends. Bad input raises InvalidInput
    naming the field; a failure after the env exists closes it, so nothing is left behind."""
    if not isinstance(task, TaskSpec):
        raise InvalidInput("task must be a TaskSpec (see sim.suites.get_task)", field="task")
    seed = _validate_seed(seed)
    perturbation = perturbations.validate(perturbation)
    session_id = validate_name(session_id, "session_id") if session_id is not None else uuid.uuid4().hex[:12]
    states = task_init_states(task)
    if init_state is not None:
        if isinstance(init_state, bool) or not isinstance(init_state, (int, np.integer)):
            raise InvalidInput(f"init_state must be an integer, got {init_state!r}", field="init_state")
        n = 0 if states is None else len(states)
        if not 0 <= init_state < n:
            raise InvalidInput(f"init_state must be in [0, {n}) for task {task.name}, got {init_state}",
                               field="init_state")
    ensure_libero()
    scene = scenes.take(task.bddl_path) if scenes is not None else None
    if scene is None:
        scene = build_scene(task)
    session: LiberoSession | None = None
    try:
        session = LiberoSession(task, scene, seed, perturbation, session_id, states, pool=scenes)
        session.reset(seed=seed, init_state=init_state)
    except BaseException:
        if session is not None:
            session._pool = None  # a scene that failed to start an episode is not offered again
            session.close()
        else:
            scene.close()
        raise
    return session


def build_scene(task: TaskSpec) -> BuiltScene:
    """A new scene of ``task``: its env, the snapshot of its model as built, and its renderer."""
    env = build_env(task)
    try:
        model = env.env.sim.model._model
        return BuiltScene(task.bddl_path, env, perturbations.ModelSnapshot.take(model), FastRenderer(model))
    except BaseException:
        with contextlib.suppress(Exception):
            env.close()
        raise


def build_env(task: TaskSpec) -> Any:
    """The bare LIBERO env of ``task`` as a session runs it (OSC_POSE, no cameras, soft resets): the
    scene build that ``create_session`` starts with (``roboharness bench episode`` times it alone)."""
    from libero.libero.envs.env_wrapper import ControlEnv

    try:
        with contextlib.redirect_stdout(io.StringIO()):
            return ControlEnv(
                bddl_file_name=task.bddl_path,
                controller="OSC_POSE",
                use_camera_obs=False,
                has_renderer=False,
                has_offscreen_renderer=False,
                camera_names=[],
                hard_reset=False,  # keep one model: our renderer and perturbations hold references to it
                ignore_done=True,  # the session, not robosuite's horizon, decides when an episode ends
            )
    except AssertionError as exc:
        raise InvalidInput(f"cannot load BDDL file {task.bddl_path!r}: {exc}", field="bddl_path") from exc
    except Exception as exc:
        raise SimulationError(f"creating the LIBERO env for {task.suite}/{task.name} failed: {exc}") from exc


__all__ = ["CAMERA_ALIASES", "LiberoSession", "build_env", "build_scene", "create_session"]
