"""The learned policies behind the policy port: a trained BCNet plus its input adapter.

``LearnedBCPolicy`` reads the session's Observation (robot state, perceived poses, perceived
articulation) and the subtask's instruction (and its skill, for a net trained with the skill input);
it never sees ground truth. It attempts whatever it is
asked: a skill it has no data for fails because the network does the wrong thing, not because of a
check. ``check`` refuses only what its input adapter cannot build (the object it must look at is not
perceived). Its horizon is 1.5x its longest demonstration — a property of its data.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import InvalidState
from core.paths import WEIGHTS_DIR
from memory_store.encoders import shared_text_encoder
from policies.learned.ensemble import ensemble_step
from policies.learned.features import Grounding, ground, state_features
from policies.learned.instructions import instruction_of
from policies.learned.language import embed
from policies.port import Policy
from sim.subtasks import ARTICULATED_SKILLS, Subtask
from sim.types import Observation


class LearnedBCPolicy(Policy):
    """A behaviour-cloned, language-conditioned policy loaded from a weight file."""

    name = "learned_bc"

    def __init__(self, weights: str | Path | None = None, name: str | None = None,
                 ensemble_decay: float = 0.5) -> None:
        import torch

        # One intra-op thread: a 200k-parameter MLP gains nothing from more, and on a loaded machine
        # torch's spinning worker threads made one forward pass ~30x slower (175 ms vs 5 ms, measured).
        torch.set_num_threads(1)
        if name is not None:
            self.name = name
        path = Path(weights) if weights is not None else WEIGHTS_DIR / f"{self.name}.pt"
        self.weights_path = path
        self.net, self.meta = _weights(path)
        self.chunk = int(self.net.cfg.chunk)
        self.horizon: int = max(100, int(1.5 * int(self.meta.get("max_demo_steps", 300))))
        self._decay = ensemble_decay
        self._g: Grounding | None = None
        self._lang: Any = None
        self._skill: Any = None
        self._t = 0
        self._pending: list[tuple[int, np.ndarray]] = []  # (step predicted at, chunk) for ensembling

    @classmethod
    def preload(cls) -> None:
        path = WEIGHTS_DIR / f"{cls.name}.pt"
        if path.is_file():  # the base class names no shipped file
            _weights(path)
        shared_text_encoder().warm_up()  # its language conditioning

    # ----- the port -------------------------------------------------------------------------------

    def check(self, subtask: Subtask, obs: Observation) -> None:
        """Raise OutOfCompetence only when the input cannot be built from what is perceived."""
        ground(subtask, obs, needs_joint=subtask.skill in ARTICULATED_SKILLS)

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        import torch

        self._g = ground(subtask, obs, needs_joint=subtask.skill in ARTICULATED_SKILLS)
        self._lang = torch.from_numpy(embed(instruction_of(subtask))).unsqueeze(0)
        self._skill = self.net.skill_onehot([subtask.skill]) if self.net.cfg.skills else None
        self._t = 0
        self._pending = []

    def act(self, obs: Observation) -> np.ndarray | None:
        """One OSC_POSE action; with chunks, the temporally ensembled prediction for this step."""
        import torch

        if self._g is None:

            raise InvalidState(f"{self.name}: act() before reset()")
        if self._t >= self.horizon:
            return None
        x = torch.from_numpy(state_features(obs, self._g)).unsqueeze(0)
        with torch.no_grad():
            chunk = self.net(x, self._lang, self._skill)[0].numpy().astype(np.float64)
        action, self._pending = ensemble_step(self._pending, self._t, chunk, self._decay)
        self._t += 1
        return action

    def describe(self) -> dict[str, Any]:
        """What it was trained on (for cards and reports)."""
        keys = ("skills", "training_specs", "episodes", "samples", "seed", "loss_last")
        return {"name": self.name, "weights": str(self.weights_path), "chunk": self.chunk,
                "horizon": self.horizon, **{k: self.meta.get(k) for k in keys}}


_loaded: dict[tuple[str, int, int], tuple[Any, dict[str, Any]]] = {}
_loaded_lock = threading.Lock()


def _weights(path: Path) -> tuple[Any, dict[str, Any]]:
    """A weight file's network, loaded once per process and file version (a retrained file is read
    anew): every run_policy builds a fresh policy, and the network is only ever evaluated."""
    from policies.learned.model import load_weights

    st = path.stat() if path.is_file() else None
    if st is None:
        return load_weights(path)  # which says what is missing
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    with _loaded_lock:
        if key not in _loaded:
            _loaded[key] = load_weights(path)
        net, meta = _loaded[key]
    return net, dict(meta)


class ArticulatedBCPolicy(LearnedBCPolicy):
    """Language-conditioned clone for drawers, stove knob, microwave door, and bowl -> plate."""

    name = "bc_articulated"

    def __init__(self, weights: str | Path | None = None) -> None:
        super().__init__(weights)


class PickPlaceBCPolicy(LearnedBCPolicy):
    """Pick-and-place-focused clone with 4-step action chunks (temporal ensembling)."""

    name = "bc_pickplace"

    def __init__(self, weights: str | Path | None = None) -> None:
        super().__init__(weights)
