"""On-demand rendering with a plain ``mujoco.Renderer``, tuned for the CPU software renderer.

LIBERO's camera observations cost ~80-90 ms per 128x128 frame because every step renders with a
4096² shadow map, reflections and the collision geoms drawn under the visual meshes. Here a frame
is drawn only when asked for, with shadows and reflections off, a small shadow map and geom group 0
(collision geoms) hidden — about 5-10x faster (FACTS.md, ``roboharness bench sim``).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from core.errors import InvalidInput, SimulationError

# Public camera names -> MuJoCo camera names in LIBERO scenes.
CAMERA_ALIASES: dict[str, str] = {"agentview": "agentview", "wrist": "robot0_eye_in_hand"}
MIN_SIZE, MAX_SIZE = 16, 1024
SHADOW_SIZE = 256  # only used if a caller re-enables shadows; the context allocates it once


def validate_size(size: Any) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not MIN_SIZE <= size <= MAX_SIZE:
        raise InvalidInput(f"size must be an integer in [{MIN_SIZE}, {MAX_SIZE}], got {size!r}", field="size")
    return int(size)


class FastRenderer:
    """Renders the cameras of one MuJoCo model; one GL context per requested image size."""

    def __init__(self, model: Any, max_contexts: int = 2) -> None:
        import mujoco

        self._mujoco = mujoco
        self._model = model
        self._renderers: dict[int, Any] = {}
        self._max_contexts = max_contexts
        self._option = mujoco.MjvOption()
        self._option.geomgroup[0] = 0  # collision geoms: invisible to a camera anyway, costly to draw
        model.vis.quality.shadowsize = SHADOW_SIZE

    def camera_id(self, camera: str) -> int:
        name = CAMERA_ALIASES.get(camera, camera)
        cid = self._mujoco.mj_name2id(self._model, self._mujoco.mjtObj.mjOBJ_CAMERA, name)
        if cid < 0:
            names = [self._model.camera(i).name for i in range(self._model.ncam)]
            raise InvalidInput(f"unknown camera {camera!r}; one of {', '.join(list(CAMERA_ALIASES) + names)}",
                               field="cameras")
        return int(cid)

    def _renderer(self, size: int) -> Any:
        r = self._renderers.get(size)
        if r is not None:
            return r
        if len(self._renderers) >= self._max_contexts:  # bound GL memory: drop the oldest context
            oldest = next(iter(self._renderers))
            self._renderers.pop(oldest).close()
        g = self._model.vis.global_
        g.offwidth, g.offheight = max(g.offwidth, size), max(g.offheight, size)
        try:
            r = self._mujoco.Renderer(self._model, height=size, width=size)
        except Exception as exc:  # no EGL/OSMesa, or a context failure
            raise SimulationError(f"cannot create an offscreen renderer (MUJOCO_GL="
                                  f"{os.environ.get('MUJOCO_GL')}): {exc}") from exc
        flags = r.scene.flags
        flags[self._mujoco.mjtRndFlag.mjRND_SHADOW] = False
        flags[self._mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self._renderers[size] = r
        return r

    def render(self, data: Any, camera: str, size: int) -> np.ndarray:
        """An HxWx3 uint8 image, row 0 at the top (not robosuite's upside-down convention)."""
        cid = self.camera_id(camera)
        r = self._renderer(validate_size(size))
        r.update_scene(data, camera=cid, scene_option=self._option)
        return r.render().copy()

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()
