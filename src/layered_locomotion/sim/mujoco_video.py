"""Optional offscreen video of a MuJoCo run.

Rendering needs an OpenGL platform chosen before MuJoCo is imported
(``MUJOCO_GL=egl`` or ``MUJOCO_GL=osmesa`` on a machine without a display)
and OpenCV (``cv2``) to write the MP4. When either is missing the video is
skipped with one warning; the run itself never fails because of it. Without
``MUJOCO_GL`` and without a display MuJoCo would try GLFW, which cannot work
there and prints its own errors: the video is skipped before that.

The scene has no sky (MuJoCo draws black above the horizon), so the camera
looks down by more than half its vertical field of view: the top edge of the
frame stays below the horizon and the floor fills the frame.
"""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path

import mujoco
import numpy as np

HORIZON_MARGIN_DEG = 3.0  # how far below the horizon the frame's top edge looks [deg]


def gl_platform_problem(environ: dict[str, str] | None = None) -> str | None:
    """Why offscreen rendering cannot start here (None if it may): no
    ``MUJOCO_GL`` and no display for GLFW, MuJoCo's default platform on Linux."""
    environ = os.environ if environ is None else environ
    if environ.get("MUJOCO_GL") or not sys.platform.startswith("linux"):
        return None
    if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"):
        return None
    return "MUJOCO_GL is not set and there is no display for GLFW"


def camera_elevation(model: mujoco.MjModel) -> float:
    """Elevation of the tracking camera [deg] (negative: looking down) that keeps
    the horizon above the frame for the model's vertical field of view."""
    return -(0.5 * float(model.vis.global_.fovy) + HORIZON_MARGIN_DEG)


class VideoRecorder:
    """Renders frames at ``fps`` from a tracking camera and writes ``path`` (MP4)."""

    def __init__(self, model: mujoco.MjModel, *, path: str, fps: float, width: int = 640, height: int = 480) -> None:
        self.path = Path(path)
        self.fps = fps
        self.period = 1.0 / fps
        self.next_time = 0.0
        self.renderer = None
        self.writer = None
        reason = gl_platform_problem()
        if reason is None:
            try:
                import cv2

                self.renderer = mujoco.Renderer(model, height, width)
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self.writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height))
            except Exception as error:  # no GL platform, no cv2: skip, say why
                reason = f"{type(error).__name__}: {error}"
        if reason is not None:
            warnings.warn(
                f"video skipped ({reason}); offscreen rendering needs "
                "MUJOCO_GL=egl or MUJOCO_GL=osmesa set before Python starts, and opencv-python",
                RuntimeWarning,
                stacklevel=2,
            )
            self.close()
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = 1
        self.camera.distance = 2.5
        self.camera.elevation = camera_elevation(model)
        self.camera.azimuth = 135.0

    @property
    def active(self) -> bool:
        return self.renderer is not None

    def maybe_capture(self, data: mujoco.MjData, *, time: float) -> None:
        """Render a frame if one is due at ``time`` [s]."""
        if not self.active or time + 1e-9 < self.next_time:
            return
        self.next_time += self.period
        self.renderer.update_scene(data, camera=self.camera)
        frame = np.ascontiguousarray(self.renderer.render()[:, :, ::-1])  # RGB -> BGR
        self.writer.write(frame)

    def close(self) -> None:
        # Closed explicitly: a renderer left to the garbage collector at exit prints a traceback.
        if self.writer is not None:
            self.writer.release()
            self.writer = None
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None
