"""The policy base every policy derives from, whatever it is inside (planner, network, remote server).

A policy keeps its native inputs and outputs; its adapter maps the session's Observation to them and
its outputs to OSC_POSE actions (sim.port). Only ``name`` and ``act`` are required. Everything else a
policy may offer is declared here with the default that holds for a policy that does not offer it,
as openpi's ``BasePolicy`` declares ``reset``: the runner reads each one directly.

    class Hold(Policy):
        name = "hold"
        def act(self, obs): return np.array([0, 0, 0, 0, 0, 0, -1.0])

Planners check before acting whether they can act at all (``check``) and raise
core.errors.OutOfCompetence with the reason when they cannot. Cross-cutting concerns (the safety
filter, recording a rollout) are :class:`PolicyWrapper` subclasses around a policy, as openpi's
``PolicyRecorder`` wraps one.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim.subtasks import Subtask
from sim.types import Observation


class Policy(abc.ABC):
    """A skill the agent can run: ``reset`` for a subtask, then ``act`` until it returns None."""

    # What the runner renders for this policy every step (session.observe(cameras, image_size));
    # a policy that reads no pixels gets observations without images, which cost nothing to render.
    cameras: tuple[str, ...] = ()
    image_size: int = 128
    # A policy whose motion ends by itself may finish it (release, retreat) for up to this many steps
    # after the goal holds, whatever shorter wrap-up the caller allows.
    finish_steps: int = 0
    # The step budget its own data gives it (a learned policy: 1.5x its longest demonstration).
    horizon: int | None = None

    @property
    @abc.abstractmethod
    def name(self) -> str:
        """The name rollouts are recorded under (the registry's name for it)."""

    def check(self, subtask: Subtask, obs: Observation) -> None:
        """Raise OutOfCompetence (with a reason) if this policy cannot attempt the subtask at all.
        A policy without a competence check attempts whatever it is asked."""
        return None

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        """Prepare for a subtask (a planner plans here)."""
        return None

    @abc.abstractmethod
    def act(self, obs: Observation) -> NDArray[np.float64] | None:
        """The next action (7 floats, OSC_POSE delta + gripper), or None when the policy is done."""

    @property
    def failure_reason(self) -> str | None:
        """Why its motion ended without the goal, in its own terms (TAMP: which plan step failed)."""
        return None

    @property
    def log(self) -> Sequence[str]:
        """What it noted while acting (its motion log), for the rollout's record."""
        return ()

    def bind_scene_map(self, places: Mapping[str, NDArray[np.float64]]) -> None:
        """The scene's map of named places (``SimSession.region_positions``), given before ``check``;
        a planner that places things in named table zones keeps it."""
        return None

    @classmethod
    def preload(cls) -> None:
        """Load what building and running this policy needs (weights, encoders) before its first run:
        the server calls it in the background when it starts. A policy with nothing to load does nothing."""
        return None

    def connect(self) -> dict[str, Any]:
        """Reach whatever the policy runs on and return its metadata; raise PolicyUnavailable when it
        cannot be reached. A local policy has nothing to reach."""
        return {}

    def close(self) -> None:
        """Release what ``connect`` opened."""
        return None


class PolicyWrapper(Policy):
    """A policy around another: offers what the inner one offers; subclasses change ``act``."""

    def __init__(self, inner: Policy) -> None:
        self.inner = inner
        # What a policy reads and asks for is fixed once it is built, so it is taken over once.
        self.cameras = inner.cameras
        self.image_size = inner.image_size
        self.finish_steps = inner.finish_steps
        self.horizon = inner.horizon

    @property
    def name(self) -> str:
        return self.inner.name

    def check(self, subtask: Subtask, obs: Observation) -> None:
        self.inner.check(subtask, obs)

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        self.inner.reset(subtask, obs)

    def act(self, obs: Observation) -> NDArray[np.float64] | None:
        return self.inner.act(obs)

    @property
    def failure_reason(self) -> str | None:
        return self.inner.failure_reason

    @property
    def log(self) -> Sequence[str]:
        return self.inner.log

    def bind_scene_map(self, places: Mapping[str, NDArray[np.float64]]) -> None:
        self.inner.bind_scene_map(places)

    def connect(self) -> dict[str, Any]:
        return self.inner.connect()

    def close(self) -> None:
        self.inner.close()
