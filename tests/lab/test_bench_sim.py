"""The sim benchmark runs and reports the figures the issue asks for (slow: two LIBERO envs)."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.sim, pytest.mark.slow]


def test_quick_bench_reports_creation_steps_and_render_speedup():
    from lab.bench.sim import run

    report = run(quick=True)
    f = report.figures
    for key in ("env_create_s", "steps_per_s_cameras_off", "fps_128_ours", "fps_128_libero_default",
                "render_speedup"):
        assert f[key] > 0, key
    assert f["render_speedup"] > 2.0  # measured 8-9x; a regression to LIBERO's settings would show here
    assert f["agentview_mean_abs_diff_vs_libero"] < 10.0  # both renderers draw the same scene
    assert f["libero_frame_std"] > 5.0  # and LIBERO's frame is a real picture
    assert "render speed-up" in report.table()
