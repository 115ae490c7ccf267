"""A session that records itself: every step taken through it — by any policy, bridge or tool —
is recorded (robot state, action), and every ``every``-th step a frame is rendered on demand, at
256x256 by default, with what runs at that moment (the subtask and its policy) written on it.

It wears the SimSession port, so the rest of the server does not know it is being filmed; the
episode's video comes out at the end (``save``). A frame is taken with ``SimSession.film_frame``, which
reads no perception and draws from none of the episode's noise generators: a filmed episode sees exactly
what the same episode unfilmed sees, under sensor noise too.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from core import phases
from sim.recording import EpisodeRecorder, captioned
from sim.types import Observation

FILM_SIZE = 256  # pixels, square: what people look at (policies' own inputs are rendered apart)


class RecordedSession:
    def __init__(self, inner: Any, camera: str = "agentview", size: int = FILM_SIZE, every: int = 2, fps: int = 10):
        self._inner = inner
        self.every = max(1, int(every))
        self.size = int(size)
        self.caption: tuple[str, ...] = ()  # written on every frame from now on (see caption())
        self.recorder = EpisodeRecorder(camera=camera, fps=fps)
        self._frame(action=None)

    def __getattr__(self, name: str) -> Any:  # everything else is the wrapped session's
        return getattr(self._inner, name)

    @property
    def instruction(self) -> str:
        return self._inner.instruction

    def step(self, action: np.ndarray) -> Observation:
        obs = self._inner.step(action)
        if obs.step % self.every == 0:
            self._frame(action)
        else:
            self.recorder.record(obs, action)
        return obs

    def reset(self, seed: int | None = None, init_state: int | None = None) -> Observation:
        obs = self._inner.reset(seed=seed, init_state=init_state)
        self.recorder = EpisodeRecorder(camera=self.recorder.camera, fps=self.recorder.fps)
        self._frame(action=None)
        return obs

    def _frame(self, action: np.ndarray | None) -> None:
        """Render, caption and record the current step."""
        with phases.timed("film"):
            frame = self._inner.film_frame(self.recorder.camera, self.size)
            cam = self.recorder.camera
            frame.images[cam] = captioned(frame.images[cam], self.caption)
            self.recorder.record(frame, action)

    def save(self, directory: Path) -> dict[str, str]:
        return self.recorder.save(directory, video="mp4")


def caption(session: Any, *lines: str) -> None:
    """Say on a filmed session's frames what runs now (a subtask and its policy, a bridge); a session
    that is not filmed is left alone."""
    if isinstance(session, RecordedSession):
        session.caption = tuple(lines)
