"""MuJoCo video: skipped quietly without a GL platform, no black sky band."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from layered_locomotion.sim.mujoco_video import camera_elevation, gl_platform_problem

pytestmark = pytest.mark.usefixtures("repo_cwd")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="GLFW is the default platform on Linux")
def test_gl_platform_problem_without_mujoco_gl_or_display():
    assert "MUJOCO_GL" in gl_platform_problem({})
    assert gl_platform_problem({"MUJOCO_GL": "egl"}) is None
    assert gl_platform_problem({"DISPLAY": ":0"}) is None


def test_camera_keeps_the_horizon_above_the_frame():
    import mujoco

    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom type='plane' size='1 1 1'/></worldbody></mujoco>")
    for fovy in (45.0, 60.0):
        model.vis.global_.fovy = fovy
        assert camera_elevation(model) + fovy / 2 < 0.0  # the top edge of the frame looks down


def test_video_without_a_platform_is_skipped_with_one_warning_and_no_glfw_errors(tmp_path, monkeypatch, capfd):
    from layered_locomotion.testing.stacks import (
        build_layer_from_dict,
        standing_stack_dict,
    )

    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if not sys.platform.startswith("linux"):
        pytest.skip("GLFW is the default platform on Linux")
    with pytest.warns(RuntimeWarning, match="video skipped") as caught:
        sim = build_layer_from_dict(standing_stack_dict(), "sim", video_path=str(tmp_path / "v.mp4"))
    assert sum("video skipped" in str(w.message) for w in caught) == 1
    assert not [str(w.message) for w in caught if "GLFW" in type(w.message).__name__]  # GLFW never tried
    sim.reset()
    sim.close()
    assert "GLFW" not in capfd.readouterr().err
    assert not (tmp_path / "v.mp4").exists()


_RENDER = textwrap.dedent(
    """
    import sys, warnings
    import numpy as np
    warnings.simplefilter("error", RuntimeWarning)
    from layered_locomotion.messages import WbcCommand
    from layered_locomotion.testing.stacks import build_layer_from_dict, standing_stack_dict
    try:
        sim = build_layer_from_dict(standing_stack_dict(), "sim", video_path=sys.argv[1], video_fps=50.0)
    except RuntimeWarning as warning:
        print("SKIP", warning)
        raise SystemExit(0)
    sim.reset()
    for tick in range(40):
        sim.step(WbcCommand(tick=tick), tick=tick, time=tick * sim.base_dt)
    sim.close()
    import cv2
    ok, frame = cv2.VideoCapture(sys.argv[1]).read()
    assert ok
    rows = frame.reshape(frame.shape[0], -1).max(axis=1)
    print("BLACK_ROWS", int((rows < 10).sum()))
    """
)


def test_rendered_frame_has_no_black_band(tmp_path):
    pytest.importorskip("cv2")
    environment = {**os.environ, "MUJOCO_GL": "egl"}
    done = subprocess.run(
        [sys.executable, "-c", _RENDER, str(tmp_path / "v.mp4")],
        capture_output=True, text=True, env=environment, timeout=120, check=False,
    )
    assert done.returncode == 0, done.stderr
    if done.stdout.startswith("SKIP"):
        pytest.skip(f"no EGL here: {done.stdout.strip()}")
    assert "BLACK_ROWS 0" in done.stdout, done.stdout
