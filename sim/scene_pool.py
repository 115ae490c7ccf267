"""Built LIBERO scenes kept after their session ends, for the next session of the same task.

A scene costs 3-18 s to build and ~2 GB to hold (FACTS.md); resetting one costs a fraction of a
second. A session of a task whose scene a closed session left here is started by a soft reset of that
scene instead of a rebuild, with the renderer (its render-only mesh copy and GL contexts) that went
with it. Why that is the same episode as on a fresh build: every episode starts with the session's own
seeded reset (sim/session.py), which clears the MuJoCo state, restores the fixtures' frames
(sim/soft_reset.py) and the model arrays perturbations edit (from the snapshot taken when the scene was
built), reloads the controller and re-seeds every generator; ``roboharness bench episode`` compares a
reused scene's episode with the same episode on a fresh build, call by call and stored rollout by
stored rollout.

At most ``capacity`` scenes wait here (one by default); a session of another task evicts them before
its own scene is built, so the pool never holds more than the one scene a next episode may want.
"""

from __future__ import annotations

import atexit
import contextlib
import threading
from dataclasses import dataclass
from typing import Any


@dataclass
class BuiltScene:
    """A task's built env with what a session derives from it once (never anything of an episode)."""

    key: str  # the BDDL file the env was built from
    env: Any  # LIBERO's ControlEnv
    snapshot: Any  # sim.perturbations.ModelSnapshot of the model as built
    renderer: Any  # sim.rendering.FastRenderer of that model

    def close(self) -> None:
        try:
            self.renderer.close()
        finally:
            with contextlib.suppress(Exception):
                self.env.close()


class ScenePool:
    def __init__(self, capacity: int = 1) -> None:
        if capacity < 0:
            raise ValueError("capacity must be >= 0")
        self.capacity = capacity
        self._lock = threading.Lock()
        self._idle: list[BuiltScene] = []

    def take(self, key: str) -> BuiltScene | None:
        """A waiting scene built from ``key``, or None; scenes of other tasks are closed first, so that a
        scene built next does not sit beside one nobody will ask for."""
        with self._lock:
            found = next((s for s in self._idle if s.key == key), None)
            others = [s for s in self._idle if s is not found]
            self._idle = []
        for s in others:
            s.close()
        return found

    def give(self, scene: BuiltScene) -> None:
        """Keep a scene whose session ended; beyond the capacity the oldest waiting one is closed."""
        # atexit runs last-registered first, and MuJoCo registers eglTerminate when it makes its first
        # GL context: registered again now, after every context of this scene, the pool frees its
        # scenes while EGL is still up (a context freed after eglTerminate raises at exit)
        atexit.unregister(self.clear)
        atexit.register(self.clear)
        with self._lock:
            self._idle.append(scene)
            evicted = self._idle[:-self.capacity] if self.capacity else list(self._idle)
            self._idle = self._idle[len(evicted):]
        for s in evicted:
            s.close()

    def clear(self) -> None:
        with self._lock:
            idle, self._idle = self._idle, []
        for s in idle:
            s.close()

    def __len__(self) -> int:
        with self._lock:
            return len(self._idle)


SCENES = ScenePool()  # the process's pool: the server's sessions start from it (tools.sessions.LiberoBackend)
