"""The narrow port every policy implements, whatever it is inside (planner, network, remote server).

A policy keeps its native inputs and outputs; its adapter maps the session's Observation to them and
its outputs to OSC_POSE actions (sim.port). Planners check before acting whether they can act at all
(``check``) and raise core.errors.OutOfCompetence with the reason when they cannot.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from sim.subtasks import Subtask
from sim.types import Observation


@runtime_checkable
class Policy(Protocol):
    name: str

    def check(self, subtask: Subtask, obs: Observation) -> None:
        """Raise OutOfCompetence (with a reason) if this policy cannot attempt the subtask at all."""

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        """Prepare for a subtask (a planner plans here)."""

    def act(self, obs: Observation) -> np.ndarray | None:
        """The next action (7 floats, OSC_POSE delta + gripper), or None when the policy is done."""
