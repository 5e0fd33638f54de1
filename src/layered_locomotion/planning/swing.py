"""Swing-foot trajectories."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class SwingSample(NamedTuple):
    position: np.ndarray  # [m]
    velocity: np.ndarray  # [m/s]
    acceleration: np.ndarray  # [m/s^2]


def _blend(s: float) -> tuple[float, float, float]:
    """Quintic 0 -> 1 on s in [0, 1] with zero slope and curvature at both ends:
    value and its first two derivatives with respect to s."""
    s = min(max(s, 0.0), 1.0)
    value = 10 * s**3 - 15 * s**4 + 6 * s**5
    first = 30 * s**2 - 60 * s**3 + 30 * s**4
    second = 60 * s - 180 * s**2 + 120 * s**3
    return value, first, second


class SwingTrajectory:
    """Foot path from lift-off to touchdown: horizontal motion along a quintic
    blend, vertical motion up to ``apex`` above the higher end point at
    mid-swing and down again, each half a quintic blend. Position, velocity and
    acceleration are continuous (zero velocity and acceleration at lift-off,
    apex height and touchdown). Outside [start, end] the foot rests at the ends.

    Args:
        start_time, end_time: lift-off and touchdown times [s].
        start, end: lift-off and touchdown positions [m].
        apex: clearance above the higher end point [m].
    """

    def __init__(self, *, start_time: float, end_time: float, start: np.ndarray, end: np.ndarray, apex: float) -> None:
        if not end_time > start_time:
            raise ValueError("swing must end after it starts")
        self.start_time, self.end_time = start_time, end_time
        self.start, self.end = np.asarray(start, float), np.asarray(end, float)
        self.top = max(self.start[2], self.end[2]) + apex

    def __call__(self, time: float) -> SwingSample:
        duration = self.end_time - self.start_time
        s = (time - self.start_time) / duration
        value, first, second = _blend(s)
        delta = self.end - self.start
        position = self.start + value * delta
        velocity = first / duration * delta
        acceleration = second / duration**2 * delta
        # Vertical: two half-swings.
        half = duration / 2
        if s < 0.5:
            z0, z1, u = self.start[2], self.top, (time - self.start_time) / half
        else:
            z0, z1, u = self.top, self.end[2], (time - self.start_time - half) / half
        zv, zf, zs = _blend(u)
        position[2] = z0 + zv * (z1 - z0)
        velocity[2] = zf / half * (z1 - z0)
        acceleration[2] = zs / half**2 * (z1 - z0)
        if not 0.0 <= s <= 1.0:
            velocity[:] = 0.0
            acceleration[:] = 0.0
        return SwingSample(position, velocity, acceleration)
