"""``roboharness bench sim``: env creation, physics steps/s with cameras off, and on-demand frames/s
at 128x128 with our renderer against LIBERO's default camera path, measured in the same run.

LIBERO's path is ``OffScreenRenderEnv`` with 128x128 camera observations: robosuite renders each
camera with ``MjSim.render`` on its own offscreen context, with the model's visual settings as
loaded (4096² shadow map, shadows, reflections, collision geoms drawn). Both renderers draw the same
scene (libero_goal task 0, seed 0) from the same two cameras, alternating in rounds.
"""

from __future__ import annotations

import contextlib
import gc
import io
import statistics
import time
from typing import Any

import numpy as np

from lab.report import BenchReport
from sim.libero_setup import ensure_libero
from sim.port import ACTION_DIM
from sim.rendering import FastRenderer
from sim.session import create_session
from sim.suites import get_task

BENCH_SUITE, BENCH_TASK = "libero_goal", 0
LIBERO_CAMERAS = ("agentview", "robot0_eye_in_hand")


def _timed(fn: Any, n: int) -> float:
    """Calls per second of ``fn`` over n calls."""
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return n / (time.perf_counter() - t0)


def _ours(quick: bool) -> dict[str, float]:

    task = get_task(BENCH_SUITE, BENCH_TASK)
    t0 = time.perf_counter()
    session = create_session(task, seed=0)
    create_s = time.perf_counter() - t0
    try:
        rng = np.random.default_rng(0)
        n_steps = 60 if quick else 400
        actions = iter(rng.uniform(-0.3, 0.3, size=(n_steps, ACTION_DIM)))
        steps = _timed(lambda: session.step(next(actions)), n_steps)
        t0 = time.perf_counter()
        session.reset(seed=1)
        reset_s = time.perf_counter() - t0
        session.observe(("agentview", "wrist"), 128)  # first frame builds the GL context
        n_frames = 10 if quick else 100
        fps = 2 * _timed(lambda: session.observe(("agentview", "wrist"), 128), n_frames)
        session.observe(("agentview", "wrist"), 256)  # its own GL context
        fps_256 = 2 * _timed(lambda: session.observe(("agentview", "wrist"), 256), max(5, n_frames // 4))
    finally:
        session.close()
    return {"create_s": create_s, "reset_s": reset_s, "steps_per_s": steps, "fps_128": fps, "fps_256": fps_256}


def _libero_default(quick: bool) -> dict[str, float]:
    """LIBERO's env with its default camera observations, and both renderers on that one scene.

    The two renderers alternate in rounds on the same model, data and cameras, so that load from
    other processes on a shared machine hits both alike; the speed-up is the median round ratio.
    """

    ensure_libero()
    from libero.libero.envs import OffScreenRenderEnv

    task = get_task(BENCH_SUITE, BENCH_TASK)
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        env = OffScreenRenderEnv(bddl_file_name=task.bddl_path, camera_heights=128, camera_widths=128)
    create_s = time.perf_counter() - t0
    ours = None
    try:
        np.random.seed(0)
        env.reset()
        for _ in range(5):
            env.step(np.zeros(ACTION_DIM))
        n_steps = 5 if quick else 40
        steps_cam = _timed(lambda: env.step(np.zeros(ACTION_DIM)), n_steps)
        sim = env.env.sim
        data = sim.data._data
        ours = FastRenderer(sim.model._model)  # LIBERO's context already exists: its settings stay as loaded
        libero_cams = iter(LIBERO_CAMERAS * 100000)
        our_cams = iter(("agentview", "wrist") * 100000)
        sim.render(camera_name="agentview", width=128, height=128)  # warm-up: both contexts built
        ours.render(data, "agentview", 128)
        gl = sim._render_context_offscreen.gl_ctx
        rounds, n = (3, 8) if quick else (7, 30)
        lib_fps, our_fps = [], []
        for _ in range(rounds):
            gl.make_current()  # robosuite's render() assumes its own context is current
            lib_fps.append(_timed(lambda: sim.render(camera_name=next(libero_cams), width=128, height=128), n))
            our_fps.append(_timed(lambda: ours.render(data, next(our_cams), 128), n))  # makes its own current
        # The two renderers must draw the same picture (robosuite's rows are bottom-up).
        gl.make_current()
        theirs = sim.render(camera_name="agentview", width=128, height=128)[::-1].astype(int)
        mine = ours.render(data, "agentview", 128).astype(int)
        image_diff = float(np.abs(theirs - mine).mean())
        libero_std = float(theirs.std())
    finally:
        if ours is not None:
            ours.close()
        env.close()
    ratios = [o / lf for o, lf in zip(our_fps, lib_fps, strict=True)]
    return {"create_s": create_s, "fps_128": float(statistics.median(lib_fps)),
            "fps_128_ours_same_scene": float(statistics.median(our_fps)),
            "speedup": float(statistics.median(ratios)), "steps_per_s_with_cameras": steps_cam,
            "image_diff": image_diff, "libero_image_std": libero_std}


def run(quick: bool = False) -> BenchReport:
    """Repeat with ``roboharness bench sim [--quick]``; figures are medians over repeats when not quick."""
    repeats = 1 if quick else 3
    ours_runs, libero_runs = [], []
    for _ in range(repeats):
        ours_runs.append(_ours(quick))
        gc.collect()
        libero_runs.append(_libero_default(quick))
        gc.collect()

    def med(runs: list[dict[str, float]], key: str) -> float:
        return float(statistics.median(r[key] for r in runs))

    ours = {k: med(ours_runs, k) for k in ours_runs[0]}
    lib = {k: med(libero_runs, k) for k in libero_runs[0]}
    speedup = lib["speedup"]
    figures = {
        "env_create_s": ours["create_s"],
        "env_reset_s": ours["reset_s"],
        "steps_per_s_cameras_off": ours["steps_per_s"],
        "fps_128_ours": ours["fps_128"],
        "fps_256_ours": ours["fps_256"],
        "fps_128_libero_default": lib["fps_128"],
        "fps_128_ours_interleaved": lib["fps_128_ours_same_scene"],
        "libero_env_create_s": lib["create_s"],
        "libero_steps_per_s_two_cameras": lib["steps_per_s_with_cameras"],
        "render_speedup": speedup,
        "render_speedup_target": 5.0,
        "agentview_mean_abs_diff_vs_libero": lib["image_diff"],
        "libero_frame_std": lib["libero_image_std"],
        "repeats": repeats,
    }
    rows = [
        {"what": "env creation + first reset (s)", "ours": ours["create_s"], "LIBERO default": lib["create_s"]},
        {"what": "env steps/s", "ours": ours["steps_per_s"], "LIBERO default": lib["steps_per_s_with_cameras"]},
        {"what": "frames/s 128x128 (agentview+wrist), session observe()", "ours": ours["fps_128"],
         "LIBERO default": ""},
        {"what": "frames/s 128x128, both renderers interleaved on one scene", "ours": lib["fps_128_ours_same_scene"],
         "LIBERO default": lib["fps_128"]},
        {"what": "frames/s 256x256", "ours": ours["fps_256"], "LIBERO default": ""},
        {"what": "agentview mean |pixel diff| ours vs LIBERO (of 255)", "ours": lib["image_diff"],
         "LIBERO default": 0.0},
        {"what": "render speed-up, median of interleaved rounds (target >= 5x)", "ours": speedup,
         "LIBERO default": 1.0},
    ]
    notes = [
        f"scene: {BENCH_SUITE} task {BENCH_TASK}; ours steps with cameras off, LIBERO's with its two 128x128 "
        "camera observations on (its default)",
        "ours: mujoco.Renderer, shadows/reflections off, collision geoms (group 0) hidden, rendered on demand",
        "LIBERO default: robosuite MjSim.render on OffScreenRenderEnv's context, model visual settings as loaded "
        "(4096 shadow map, 4x MSAA, shadows, reflections, collision geoms drawn)",
        "ours additionally: no MSAA, geoms outside the view frustum culled (pixel-identical, tested), meshes "
        "drawn from a render-only copy with fewer triangles (sim.meshlod; mean |diff| < 2 of 255, tested)",
    ]
    if speedup < 5.0:
        notes.append(f"render speed-up {speedup:.2f}x is BELOW the 5x target")
    return BenchReport(name="sim", figures=figures, rows=rows, notes=notes)
