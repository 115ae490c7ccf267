"""bc_libero: one multi-task, language-conditioned policy for LIBERO's tasks, behind the policy port.

It reads the session's Observation as scene tokens (scene_tokens.py) — every perceived body and
joint, never ground truth — and an instruction, and predicts chunks of OSC_POSE actions executed
through an ACT-style temporal ensemble. Two ways in, one network:

* ``reset(subtask, obs)`` — a grounded harness subtask (run_policy): its object and target tokens are
  flagged, its skill is an input, its words are the subtask's instruction or a templated wording;
* ``start_task(instruction, obs)`` — a whole LIBERO instruction (the standalone use a VLA is measured
  in): nothing flagged, no skill; the network must find what the words refer to and do every step.

``check`` refuses only what the adapter cannot build (the subtask's object or target is not
perceived). Whatever else it is asked it attempts; where its data stop it fails by acting wrongly.
Its horizon is 1.5x the longest demonstrated subtask (whole tasks: the caller's step budget).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from core.errors import InvalidState
from core.paths import WEIGHTS_DIR
from policies.learned.ensemble import Pending, ensemble_step
from policies.learned.instructions import subtask_wordings
from policies.learned.language import embed, embed_many
from policies.learned.scene_tokens import (
    ROLE_SLICE,
    SceneLayout,
    observation_arrays,
    observation_layout,
    subtask_roles,
    tokens,
)
from policies.port import Policy
from sim.subtasks import Subtask
from sim.types import Observation


class LiberoBCPolicy(Policy):
    """The generalist clone: a SceneNet (policies/learned/scene_model.py) loaded from a weight file."""

    name = "bc_libero"

    def __init__(self, weights: str | Path | None = None, ensemble_decay: float = 0.5) -> None:
        import torch

        from policies.learned.scene_model import load_scene_weights

        torch.set_num_threads(1)  # a small net gains nothing from more threads on a shared machine
        self.weights_path = Path(weights) if weights is not None else WEIGHTS_DIR / f"{self.name}.pt"
        self.net, self.meta = load_scene_weights(self.weights_path)
        self.chunk = int(self.net.cfg.chunk)
        self.horizon: int = max(100, int(1.5 * int(self.meta.get("max_subtask_steps", 300))))
        self._decay = ensemble_decay
        self._layout: SceneLayout | None = None
        self._roles: np.ndarray | None = None
        self._inputs: dict[str, Any] = {}
        self._t = 0
        self._limit = self.horizon
        self._pending: Pending = []

    # ----- the port -------------------------------------------------------------------------------

    def check(self, subtask: Subtask, obs: Observation) -> None:
        """Raise OutOfCompetence only when the subtask's object or target is not perceived."""
        subtask_roles(observation_layout(obs), subtask)

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        layout = observation_layout(obs)
        words = subtask.instruction.strip() or subtask_wordings(subtask)[0]
        self._begin(layout, subtask_roles(layout, subtask), words, subtask.skill, self.horizon)

    def start_task(self, instruction: str, obs: Observation, max_steps: int | None = None) -> None:
        """Begin a whole task from its instruction alone (no grounding): the standalone use."""
        self._begin(observation_layout(obs), None, instruction, None, max_steps or 10**9)

    def act(self, obs: Observation) -> np.ndarray | None:
        """One action: the temporal ensemble of the chunks predicted for this step."""
        import torch

        if self._layout is None:
            raise InvalidState(f"{self.name}: act() before reset() or start_task()")
        if self._t >= self._limit:
            return None
        robot, pos, quat, box, jv = observation_arrays(obs, self._layout)
        tok = tokens(self._layout, robot, pos, quat, box, jv)
        if self._roles is not None:
            tok[:, ROLE_SLICE] = self._roles
        inp = self._inputs
        with torch.no_grad():
            chunk = self.net(torch.from_numpy(robot.astype(np.float32))[None], inp["lang"], inp["skill"],
                             torch.from_numpy(tok)[None], inp["text_ids"], inp["vocab"], inp["pad"])[0]
        action, self._pending = ensemble_step(self._pending, self._t, chunk.numpy().astype(np.float64), self._decay)
        self._t += 1
        return action

    def describe(self) -> dict[str, Any]:
        keys = ("tasks", "episodes", "samples", "seed", "loss_last", "train_seconds")
        return {"name": self.name, "weights": str(self.weights_path), "chunk": self.chunk, "horizon": self.horizon,
                **{k: self.meta.get(k) for k in keys}}

    # ----- internals ------------------------------------------------------------------------------

    def _begin(self, layout: SceneLayout, roles: np.ndarray | None, words: str, skill: str | None,
               limit: int) -> None:
        import torch

        self._layout, self._roles = layout, roles
        self._inputs = {
            "lang": torch.from_numpy(embed(words))[None],
            "skill": self.net.skill_onehot(skill),
            "text_ids": torch.arange(layout.n)[None],
            "vocab": torch.from_numpy(embed_many(layout.texts())),
            "pad": torch.zeros(1, layout.n, dtype=torch.bool),
        }
        self._t, self._limit, self._pending = 0, limit, []
