"""On-demand rendering with a plain ``mujoco.Renderer``, tuned for the CPU software renderer.

LIBERO's camera observations cost ~80-90 ms per 128x128 frame because every step renders with a
4096² shadow map, reflections and the collision geoms drawn under the visual meshes. Here a frame
is drawn only when asked for, with shadows and reflections off, a small shadow map, no multisampling,
geom group 0 (collision geoms) hidden, geoms outside the camera's view frustum culled before they
reach the (software) GL pipeline, and meshes drawn from a render-only copy of the model with fewer
triangles (``sim.meshlod``): the frame time is dominated by the ~240k mesh triangles of a LIBERO
scene. ``mesh_cell=0`` keeps full detail. Figures: ``roboharness bench sim``.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from core.errors import InvalidInput, SimulationError
from sim.meshlod import DEFAULT_CELL, simplified_copy

# Public camera names -> MuJoCo camera names in LIBERO scenes.
CAMERA_ALIASES: dict[str, str] = {"agentview": "agentview", "wrist": "robot0_eye_in_hand"}
MIN_SIZE, MAX_SIZE = 16, 1024
BUFFER_SIZE = 256  # the smallest offscreen buffer made: every size up to it shares one upload
SHADOW_SIZE = 256  # only used if a caller re-enables shadows; the context allocates it once
_HIDDEN_GROUP = 5  # geoms culled for one frame are moved to this group, which the option hides


def validate_size(size: Any) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not MIN_SIZE <= size <= MAX_SIZE:
        raise InvalidInput(f"size must be an integer in [{MIN_SIZE}, {MAX_SIZE}], got {size!r}", field="size")
    return int(size)


class FastRenderer:
    """Renders the cameras of one MuJoCo model at any size from one GL context.

    Uploading a LIBERO scene to a context (its ~140 MB of textures, mipmapped on the CPU) takes about 2.4 s
    for libero_goal on this CPU, longer than rebuilding the scene from a warm cache, and a session draws at
    several sizes (64 px memory frames, 128 px checks, 256 px films). So there is one context per model, its
    offscreen buffer as large as the largest size asked for (at least ``BUFFER_SIZE``), and a smaller frame
    is drawn into a viewport of it: the same projection and rasterisation as a buffer of that size, without
    a second upload.
    """

    def __init__(self, model: Any, mesh_cell: float = DEFAULT_CELL) -> None:
        """``model`` is the physics model; with ``mesh_cell`` > 0 frames are drawn from a render-only
        copy with simplified meshes (``sim.meshlod``), made on the first render; 0 draws full detail."""
        import mujoco

        self._mujoco = mujoco
        self._model = model
        self.mesh_cell = float(mesh_cell)
        self._render_model: Any = None
        self._context: _Context | None = None
        self._option = mujoco.MjvOption()
        self._option.geomgroup[0] = 0  # collision geoms: invisible to a camera anyway, costly to draw
        self._option.geomgroup[_HIDDEN_GROUP] = 0
        self._groups = model.geom_group.copy()
        self._rbound = model.geom_rbound.copy()
        model.vis.quality.shadowsize = SHADOW_SIZE
        model.vis.quality.offsamples = 0  # 4x MSAA costs half the frame time on a software renderer
        self.cull = True

    def camera_id(self, camera: str) -> int:
        name = CAMERA_ALIASES.get(camera, camera)
        cid = self._mujoco.mj_name2id(self._model, self._mujoco.mjtObj.mjOBJ_CAMERA, name)
        if cid < 0:
            names = [self._model.camera(i).name for i in range(self._model.ncam)]
            raise InvalidInput(f"unknown camera {camera!r}; one of {', '.join(list(CAMERA_ALIASES) + names)}",
                               field="cameras")
        return int(cid)

    @property
    def render_model(self) -> Any:
        """The model frames are drawn from (built on first use)."""
        if self._render_model is None:
            self._render_model = simplified_copy(self._model, self.mesh_cell) if self.mesh_cell > 0 else self._model
        return self._render_model

    def models(self) -> list[Any]:
        """Models whose appearance a perturbation must edit: physics (cameras and lights are placed by
        its kinematics) and, once it exists, the render copy (colours, light intensities)."""
        out = [self._model]
        if self._render_model is not None and self._render_model is not self._model:
            out.append(self._render_model)
        return out

    def _context_for(self, size: int) -> _Context:
        """The model's context, made (or remade with a larger buffer) so that a ``size`` frame fits."""
        ctx = self._context
        if ctx is not None and ctx.buffer_size >= size:
            return ctx
        if ctx is not None:
            ctx.close()
            self._context = None
        self._context = _Context(self._mujoco, self.render_model, max(size, BUFFER_SIZE))
        return self._context

    def outside_frustum(self, data: Any, cid: int) -> np.ndarray:
        """Mask of geoms whose bounding sphere lies wholly outside camera ``cid``'s view (square image).

        With shadows and reflections off, such a geom cannot change a single pixel.
        """
        m = self._model
        half = np.deg2rad(m.cam_fovy[cid]) / 2.0
        rot = data.cam_xmat[cid].reshape(3, 3)
        p = (data.geom_xpos - data.cam_xpos[cid]) @ rot  # camera frame: looks along -z
        depth = -p[:, 2]
        r = self._rbound
        c, s = np.cos(half), np.sin(half)
        behind = depth + r < m.vis.map.znear * m.stat.extent
        side_x = np.abs(p[:, 0]) * c - depth * s > r
        side_y = np.abs(p[:, 1]) * c - depth * s > r
        return (behind | side_x | side_y) & (r > 0)

    def render(self, data: Any, camera: str, size: int) -> np.ndarray:
        """An HxWx3 uint8 image, row 0 at the top (not robosuite's upside-down convention)."""
        cid = self.camera_id(camera)
        size = validate_size(size)
        ctx = self._context_for(size)
        model = self.render_model
        if self.cull:
            hidden = self.outside_frustum(data, cid)
            model.geom_group[hidden] = _HIDDEN_GROUP
        try:
            # The render model is structurally identical to the physics model, so it can draw its data.
            self._mujoco.mjv_updateScene(model, data, self._option, None, self._camera(cid),
                                         self._mujoco.mjtCatBit.mjCAT_ALL, ctx.scene)
        finally:
            if self.cull:
                model.geom_group[:] = self._groups
        image = ctx.draw(size)
        _release_context()
        return image

    def _camera(self, cid: int) -> Any:
        cam = self._mujoco.MjvCamera()
        cam.type = self._mujoco.mjtCamera.mjCAMERA_FIXED
        cam.fixedcamid = cid
        return cam

    def close(self) -> None:
        if self._context is not None:
            self._context.close()
            self._context = None


class _Context:
    """One GL context with a model uploaded, a scene to fill and a square offscreen buffer of
    ``buffer_size`` pixels; ``draw`` renders the filled scene into the bottom-left ``size`` square."""

    def __init__(self, mujoco: Any, model: Any, buffer_size: int) -> None:
        from mujoco import gl_context

        self._mujoco = mujoco
        g = model.vis.global_
        g.offwidth, g.offheight = max(g.offwidth, buffer_size), max(g.offheight, buffer_size)
        self.buffer_size = buffer_size
        self._gl: Any = None
        try:
            if gl_context.GLContext is not None:
                self._gl = gl_context.GLContext(buffer_size, buffer_size)
                self._gl.make_current()
            self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr)
        except Exception as exc:  # no EGL/OSMesa, or a context failure
            if self._gl is not None:
                self._gl.free()
            raise SimulationError(f"cannot create an offscreen renderer (MUJOCO_GL="
                                  f"{os.environ.get('MUJOCO_GL')}): {exc}") from exc
        self.scene = mujoco.MjvScene(model, maxgeom=10_000)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False

    def draw(self, size: int) -> np.ndarray:
        """An HxWx3 uint8 image of the scene, row 0 at the top."""
        if self._gl is not None:
            self._gl.make_current()
        rect = self._mujoco.MjrRect(0, 0, size, size)
        self._mujoco.mjr_render(rect, self.scene, self._mjr)
        out = np.empty((size, size, 3), dtype=np.uint8)
        self._mujoco.mjr_readPixels(out, None, rect, self._mjr)
        return np.flipud(out).copy()

    def close(self) -> None:
        if self._gl is not None:
            self._gl.make_current()
        self._mjr.free()
        if self._gl is not None:
            self._gl.free()
            self._gl = None


def _release_context() -> None:
    """Leave no EGL context current on this thread. A scene outlives the session that built it
    (sim/scene_pool.py) and every tool call runs in whichever worker thread is free, while EGL refuses to
    make a context current that is still current on another thread (EGL_BAD_ACCESS). MuJoCo's renderer
    makes its context current at each render, so releasing it after costs one call and nothing else."""
    if os.environ.get("MUJOCO_GL") != "egl":
        return
    from mujoco import egl
    from OpenGL import EGL

    if egl.EGL_DISPLAY is not None and EGL.eglGetCurrentContext():
        EGL.eglMakeCurrent(egl.EGL_DISPLAY, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE, EGL.EGL_NO_CONTEXT)
