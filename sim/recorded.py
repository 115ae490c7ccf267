"""A session that records itself: every step taken through it — by any policy, bridge or tool —
is recorded (robot state, action), and every ``every``-th step a frame is rendered on demand.

It wears the SimSession port, so the rest of the server does not know it is being filmed; the
episode's video comes out at the end (``save``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sim.recording import EpisodeRecorder
from sim.types import Observation


class RecordedSession:
    def __init__(self, inner: Any, camera: str = "agentview", size: int = 128, every: int = 2, fps: int = 10):
        self._inner = inner
        self.every = max(1, int(every))
        self.size = int(size)
        self.recorder = EpisodeRecorder(camera=camera, fps=fps)
        self.recorder.capture(inner, size=self.size)

    def __getattr__(self, name: str) -> Any:  # everything else is the wrapped session's
        return getattr(self._inner, name)

    @property
    def instruction(self) -> str:
        return self._inner.instruction

    def step(self, action: np.ndarray) -> Observation:
        obs = self._inner.step(action)
        if obs.step % self.every == 0:
            frame = self._inner.observe(cameras=(self.recorder.camera,), size=self.size)
            self.recorder.record(frame, action)
        else:
            self.recorder.record(obs, action)
        return obs

    def reset(self, seed: int | None = None, init_state: int | None = None) -> Observation:
        obs = self._inner.reset(seed=seed, init_state=init_state)
        self.recorder = EpisodeRecorder(camera=self.recorder.camera, fps=self.recorder.fps)
        self.recorder.capture(self._inner, size=self.size)
        return obs

    def save(self, directory: Path) -> dict[str, str]:
        return self.recorder.save(directory, video="mp4")
