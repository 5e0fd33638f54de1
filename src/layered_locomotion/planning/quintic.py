"""Piecewise-quintic CoM reference through waypoints."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from layered_locomotion.exceptions import InfeasibleRequestError
from layered_locomotion.messages import CentroidalReference, ComTrajectory


def _quintic_coefficients(
    duration: float, p0: np.ndarray, v0: np.ndarray, a0: np.ndarray, p1: np.ndarray, v1: np.ndarray, a1: np.ndarray
) -> np.ndarray:
    """Coefficients c (6, 3) of ``p(s) = Σ c_i s^i`` matching position,
    velocity and acceleration at s = 0 and s = duration."""
    T = duration
    c0, c1, c2 = p0, v0, a0 / 2.0
    # Solve for c3, c4, c5 from the end conditions.
    matrix = np.array(
        [[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]]
    )
    rhs = np.stack(
        [
            p1 - (c0 + c1 * T + c2 * T**2),
            v1 - (c1 + 2 * c2 * T),
            a1 - 2 * c2,
        ]
    )
    c345 = np.linalg.solve(matrix, rhs)
    return np.vstack([c0, c1, c2, c345])


class QuinticSpline(ComTrajectory):
    """C2 piecewise-quintic trajectory through ``positions`` at ``times``.

    Velocities at the waypoints are zero (``interior="stop"``) or, for interior
    waypoints, the central finite difference of the neighbours
    (``interior="smooth"``); accelerations at the waypoints are zero, so the
    curve is C2 either way. Before the first and after the last waypoint the
    reference stays at the end point with zero velocity and acceleration.

    Args:
        times: strictly increasing waypoint times [s], (n,).
        positions: waypoint positions [m], (n, 3).
        interior: ``"stop"`` or ``"smooth"``.
    """

    def __init__(
        self, times: Sequence[float], positions: Sequence[Sequence[float]], *, interior: str = "stop"
    ) -> None:
        self.times = np.asarray(times, dtype=float)
        self.positions = np.asarray(positions, dtype=float)
        if self.positions.shape != (len(self.times), 3) or len(self.times) < 1:
            raise InfeasibleRequestError("spline needs n >= 1 waypoints with 3-D positions")
        if np.any(np.diff(self.times) <= 0):
            raise InfeasibleRequestError(f"spline waypoint times must increase strictly: {self.times}")
        if interior not in ("stop", "smooth"):
            raise InfeasibleRequestError(f"interior must be 'stop' or 'smooth', got {interior!r}")
        velocities = np.zeros_like(self.positions)
        if interior == "smooth" and len(self.times) > 2:
            velocities[1:-1] = (self.positions[2:] - self.positions[:-2]) / (
                self.times[2:, None] - self.times[:-2, None]
            )
        zero = np.zeros(3)
        self._coefficients = [
            _quintic_coefficients(t1 - t0, p0, v0, zero, p1, v1, zero)
            for t0, t1, p0, p1, v0, v1 in zip(
                self.times[:-1], self.times[1:], self.positions[:-1], self.positions[1:], velocities[:-1], velocities[1:]
            )
        ]

    def sample(self, times) -> CentroidalReference:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        position = np.empty((len(times), 3))
        velocity = np.zeros((len(times), 3))
        acceleration = np.zeros((len(times), 3))
        segment = np.searchsorted(self.times, times, side="right") - 1
        for i, (t, index) in enumerate(zip(times, segment)):
            if index < 0:
                position[i] = self.positions[0]
            elif index >= len(self._coefficients):
                position[i] = self.positions[-1]
            else:
                c = self._coefficients[index]
                s = t - self.times[index]
                powers = s ** np.arange(6)
                position[i] = powers @ c
                velocity[i] = (np.arange(1, 6) * s ** np.arange(5)) @ c[1:]
                acceleration[i] = (np.array([2, 6, 12, 20]) * s ** np.arange(4)) @ c[2:]
        return CentroidalReference(
            times=times,
            com_position=position,
            com_velocity=velocity,
            com_acceleration=acceleration,
            angular_momentum=np.zeros((len(times), 3)),
        )
