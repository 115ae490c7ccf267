"""Recording a rollout for memory, as a wrapper around the policy that runs it.

    recorder = RecordingPolicy(policy, session, record_images_every=10)
    recorder.reset(subtask, obs)                  # node 0: the state the policy starts from
    obs = session.step(recorder.act(obs))         # driven like any policy ...
    recorder.stepped(obs)                         # ... and told the state each action led to
    trajectory = recorder.trajectory(success)     # None when it was never reset

Like openpi's ``PolicyRecorder`` it keeps what goes into the policy and what comes out: one
``memory_store.records.NodeRecord`` for the state at reset and one for the state each action led
to, with that action. A node holds the subtask's instruction, the robot state, the seconds since the
run began, an agentview frame every k steps (rendered on demand at a small size) and extras: the
step, the action that led there and, at step 0, where the moved object was perceived.

Tell it right after the step, before a goal check: the check refreshes the simulator's derived
positions, and the frame must be drawn from the same data as the robot state the step returned.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core import phases
from memory_store.records import NodeRecord, TrajectoryRecord
from policies.port import Policy, PolicyWrapper
from sim.port import SimSession
from sim.subtasks import Subtask
from sim.types import Observation

IMAGE_CAMERA = "agentview"
IMAGE_SIZE = 64


def rollout_context(session: SimSession, subtask: Subtask) -> dict[str, Any]:
    """The tags a recorded rollout is retrieved by: scene, suite, objects, perturbation, seed."""
    pert = session.perturbation
    return {
        "scene": session.task.name,
        "suite": session.task.suite,
        "objects": [o for o in (subtask.obj, subtask.target) if o],
        "perturbation": pert.category if pert is not None else "none",
        "seed": session.seed,
    }


class RecordingPolicy(PolicyWrapper):
    """Records the rollout ``inner`` takes in ``session`` as memory nodes (see the module docstring)."""

    def __init__(self, inner: Policy, session: SimSession, *, record_images_every: int = 0,
                 t0: float | None = None) -> None:
        super().__init__(inner)
        self.session = session
        self.every = record_images_every
        self.t0 = time.monotonic() if t0 is None else t0
        self.nodes: list[NodeRecord] = []
        self._subtask: Subtask | None = None
        self._steps = 0
        self._action: NDArray[np.float64] | None = None

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        self.inner.reset(subtask, obs)
        self._subtask, self.nodes, self._steps, self._action = subtask, [], 0, None
        self._record(obs)

    def act(self, obs: Observation) -> NDArray[np.float64] | None:
        self._action = self.inner.act(obs)
        return self._action

    def stepped(self, obs: Observation) -> None:
        """The state the last action led to (whoever steps the session says so, right after the step)."""
        self._steps += 1
        self._record(obs)

    def trajectory(self, success: bool) -> TrajectoryRecord | None:
        """The recorded rollout; None if the policy was never reset."""
        st = self._subtask
        if st is None:
            return None
        return TrajectoryRecord(policy=self.name, instruction=st.instruction or st.predicate, skill=st.skill,
                                nodes=self.nodes, success=success, context=rollout_context(self.session, st),
                                duration_s=time.monotonic() - self.t0)

    def _record(self, obs: Observation) -> None:
        with phases.timed("recording"):
            self._add_node(obs)

    def _add_node(self, obs: Observation) -> None:
        st, step = self._subtask, self._steps
        assert st is not None
        image = None
        if self.every and step % self.every == 0:
            image = self.session.observe(cameras=(IMAGE_CAMERA,), size=IMAGE_SIZE).images.get(IMAGE_CAMERA)
        extra: dict[str, Any] = {"step": step}
        if step == 0 and st.obj in obs.perception:
            # where the moved object was perceived at the start: what grasp learning from this rollout needs
            extra["obj_pos"] = [round(float(v), 5) for v in obs.perception[st.obj].position]
            extra["obj_quat"] = [round(float(v), 5) for v in obs.perception[st.obj].quaternion]  # x y z w
        if step > 0 and self._action is not None:
            extra["action"] = [round(float(v), 5) for v in self._action]
        self.nodes.append(NodeRecord(instruction=st.instruction or st.predicate,
                                     robot_state=np.asarray(obs.robot_state, float).copy(), image=image,
                                     t=time.monotonic() - self.t0, extra=extra))
