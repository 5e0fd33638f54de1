"""CoM reference from a velocity command (forward, lateral speed, yaw rate)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from layered_locomotion.messages import CentroidalReference, ComTrajectory
from layered_locomotion.planning.quintic import QuinticSpline


class VelocityCommandTrajectory(ComTrajectory):
    """The CoM moving at a constant body-frame velocity while the heading turns
    at a constant rate, from ``origin`` at ``start_time``; the height follows
    ``height`` (a spline of time). Horizontal motion has the closed form

        ψ(τ) = ψ0 + ω τ,   ṗ_xy = R(ψ) v_body,   p̈_xy = ω ẑ × ṗ_xy.

    Before ``start_time`` the reference rests at ``origin``.

    Args:
        start_time: [s]. origin: CoM position at start_time [m] (x, y used).
        heading: ψ0 [rad]. body_velocity: (v_forward, v_lateral) [m/s].
        yaw_rate: ω [rad/s]. height: CoM height over time (z of a QuinticSpline).
    """

    def __init__(
        self,
        *,
        start_time: float,
        origin: np.ndarray,
        heading: float,
        body_velocity: tuple[float, float],
        yaw_rate: float,
        height: QuinticSpline,
    ) -> None:
        self.start_time = start_time
        self.origin = np.asarray(origin, float)
        self.heading = heading
        self.vx, self.vy = body_velocity
        self.yaw_rate = yaw_rate
        self.height = height

    def heading_at(self, time: float) -> float:
        return self.heading + self.yaw_rate * max(time - self.start_time, 0.0)

    def sample(self, times: Sequence[float] | np.ndarray) -> CentroidalReference:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        tau = np.maximum(times - self.start_time, 0.0)
        moving = (times >= self.start_time).astype(float)
        psi0, omega = self.heading, self.yaw_rate
        psi = psi0 + omega * tau
        if abs(omega) > 1e-9:
            sin_integral = (np.sin(psi) - np.sin(psi0)) / omega  # ∫ cos ψ
            cos_integral = (np.cos(psi0) - np.cos(psi)) / omega  # ∫ sin ψ
        else:
            sin_integral, cos_integral = tau * np.cos(psi0), tau * np.sin(psi0)
        position = np.empty((len(times), 3))
        position[:, 0] = self.origin[0] + self.vx * sin_integral - self.vy * cos_integral
        position[:, 1] = self.origin[1] + self.vx * cos_integral + self.vy * sin_integral
        velocity = np.zeros((len(times), 3))
        velocity[:, 0] = moving * (self.vx * np.cos(psi) - self.vy * np.sin(psi))
        velocity[:, 1] = moving * (self.vx * np.sin(psi) + self.vy * np.cos(psi))
        acceleration = np.zeros((len(times), 3))
        acceleration[:, 0] = -omega * velocity[:, 1]
        acceleration[:, 1] = omega * velocity[:, 0]
        vertical = self.height.sample(times)
        position[:, 2] = vertical.com_position[:, 2]
        velocity[:, 2] = vertical.com_velocity[:, 2]
        acceleration[:, 2] = vertical.com_acceleration[:, 2]
        return CentroidalReference(times, position, velocity, acceleration, np.zeros((len(times), 3)))
