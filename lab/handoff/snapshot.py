"""A snapshot of a live LIBERO session, so one run of policy A serves every handoff condition.

The handoff benchmark starts policy B four ways (direct, bridged, nearest-target bridge, default
start) from *the same* terminal state of A. Re-running A for each condition costs 4× the simulation
and relies on A being bit-reproducible; restoring a snapshot instead gives every condition exactly
the same physical start, which is what "paired across conditions" should mean.

What a LIBERO/robosuite episode carries between control steps, and so what is saved:

- the MuJoCo integration state (``mj_getState`` with ``mjSTATE_INTEGRATION``: time, qpos, qvel,
  act, warm start, ctrl, applied forces, mocap poses, equality activations);
- the gripper's integrated command (robosuite keeps ``gripper.current_action`` across steps);
- the OSC controller's goal pose (recomputed from the current pose at the next action in delta
  mode, saved anyway so that a restored controller never servoes toward a stale goal);
- the session's step counter, stage latch and the perception/image noise generators (so perceived
  poses, which TAMP plans from, draw the same noise after a restore).

The session's own ``reset`` is untouched; this module only reads and writes those fields.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np


def _env(session: Any) -> Any:
    env = getattr(session, "_env", None)
    if env is None or not hasattr(env, "sim"):
        raise TypeError("snapshots need a LiberoSession (a robosuite env behind it)")
    return env


@dataclass
class SessionSnapshot:
    """Everything needed to put a session back where it was (see the module docstring)."""

    physics: np.ndarray
    gripper_action: np.ndarray
    goal_pos: np.ndarray | None
    goal_ori: np.ndarray | None
    step: int
    latched: int
    rng_perception: dict[str, Any]
    rng_image: dict[str, Any]

    @staticmethod
    def take(session: Any) -> SessionSnapshot:
        import mujoco

        env = _env(session)
        model, data = env.sim.model._model, env.sim.data._data
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        physics = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, physics, spec)
        robot = env.robots[0]
        ctrl = robot.controller
        return SessionSnapshot(
            physics=physics,
            gripper_action=np.array(robot.gripper.current_action, dtype=float, copy=True),
            goal_pos=None if getattr(ctrl, "goal_pos", None) is None else np.array(ctrl.goal_pos, copy=True),
            goal_ori=None if getattr(ctrl, "goal_ori", None) is None else np.array(ctrl.goal_ori, copy=True),
            step=int(getattr(session, "_step", 0)),
            latched=int(getattr(session, "_latched", 0)),
            rng_perception=copy.deepcopy(session._rng_perception.bit_generator.state),
            rng_image=copy.deepcopy(session._rng_image.bit_generator.state),
        )

    def restore(self, session: Any) -> None:
        import mujoco

        env = _env(session)
        model, data = env.sim.model._model, env.sim.data._data
        mujoco.mj_setState(model, data, self.physics, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(model, data)
        robot = env.robots[0]
        robot.gripper.current_action = self.gripper_action.copy()
        ctrl = robot.controller
        ctrl.update(force=True)  # the controller's cached ee pose and Jacobians follow the restored qpos
        if self.goal_pos is not None:
            ctrl.goal_pos = self.goal_pos.copy()
        if self.goal_ori is not None:
            ctrl.goal_ori = self.goal_ori.copy()
        session._step = self.step
        session._latched = self.latched
        session._rng_perception.bit_generator.state = copy.deepcopy(self.rng_perception)
        session._rng_image.bit_generator.state = copy.deepcopy(self.rng_image)
