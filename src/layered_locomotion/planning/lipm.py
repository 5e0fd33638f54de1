"""CoM reference of a linear inverted pendulum over a piecewise-linear ZMP path."""

from __future__ import annotations

import math
from typing import Protocol, Sequence

import numpy as np

from layered_locomotion.exceptions import InfeasibleRequestError
from layered_locomotion.messages import GRAVITY, CentroidalReference, ComTrajectory


class HeadingPath(Protocol):
    """A base heading over time (e.g. :class:`~layered_locomotion.planning.walk_pattern.FootstepHeading`)."""

    def heading_at(self, time: float) -> float:
        """Heading at ``time`` [s] [rad]."""

    def yaw_rate_at(self, time: float) -> float:
        """Yaw rate at ``time`` [s] [rad/s]."""


class LipmComTrajectory(ComTrajectory):
    """Horizontal CoM ``x`` of the linear inverted pendulum ``ẍ = ω² (x − p)``,
    ``ω = √(g / height)``, driven by a ZMP ``p`` that is linear between
    waypoints and constant after the last one; the CoM height is constant.

    The divergent component ``ξ = x + ẋ / ω`` is integrated backwards from the
    last ZMP waypoint (where it comes to rest) and the CoM forwards from
    ``initial_com``, both in closed form on each segment: on a segment with
    ZMP ``p(τ) = p_i + s τ``,

        ``x(τ) = p(τ) + (D/2) e^{ωτ} + E e^{−ωτ}``,  ``ξ(τ) = p(τ) + s/ω + D e^{ωτ}``.

    Position, velocity and acceleration are continuous, and the acceleration
    is exactly ``ω² (x − p)``: the contact forces that make this CoM motion
    pass through the ZMP. The ZMP of the first waypoint is moved (by under
    2 mm when the robot stands still a second first) so that the CoM starts
    at ``initial_com`` with ``initial_velocity``.

    Args:
        zmp_times: waypoint times [s], increasing, shape (n,), n >= 2.
        zmp_points: ZMP waypoints [m], shape (n, 2), world frame.
        initial_com: CoM at ``zmp_times[0]`` [m], shape (3,) (its z is the height used).
        initial_velocity: horizontal CoM velocity there [m/s], (2,) (or (3,),
            z ignored); ``None``: at rest. The first ZMP point is moved to
            give it.
        height: pendulum height [m] (CoM above the ZMP's ground).
        heading: base heading the plan asks for [rad], a
            :class:`HeadingPath` (heading and yaw rate over time), or ``None``.
    """

    def __init__(
        self,
        *,
        zmp_times: Sequence[float] | np.ndarray,
        zmp_points: Sequence[Sequence[float]] | np.ndarray,
        initial_com: np.ndarray,
        height: float,
        heading: float | HeadingPath | None = None,
        initial_velocity: np.ndarray | None = None,
    ) -> None:
        times = np.asarray(zmp_times, dtype=float)
        points = np.array(zmp_points, dtype=float)
        if times.ndim != 1 or times.size < 2 or points.shape != (times.size, 2):
            raise InfeasibleRequestError(
                f"ZMP path needs n >= 2 times and (n, 2) points, got {times.shape} and {points.shape}"
            )
        if np.any(np.diff(times) <= 0.0):
            raise InfeasibleRequestError("ZMP waypoint times must increase")
        if not height > 0.0:
            raise InfeasibleRequestError(f"pendulum height must be positive, got {height} m")
        self.omega = math.sqrt(-GRAVITY[2] / height)
        self.times = times
        self.initial_com = np.asarray(initial_com, dtype=float).copy()
        self._heading = heading
        start = self.initial_com[:2]
        self.initial_velocity = np.zeros(2) if initial_velocity is None else np.asarray(initial_velocity, float)[:2].copy()
        # ẋ(0) is affine in the first ZMP point: two evaluations give the one that makes it the initial velocity.
        velocity = self._initial_velocity(points, start)
        points_moved = points.copy()
        points_moved[0] += 1.0
        slope = self._initial_velocity(points_moved, start) - velocity
        points[0] += (self.initial_velocity - velocity) / slope
        self.zmp_points = points
        self._segments = self._solve(points, start)

    # ------------------------------------------------------------------ construction

    def _solve(self, points: np.ndarray, start: np.ndarray):
        """Per segment: start time, duration, ZMP start, slope, D, E (all (n, 2) but times)."""
        omega, times = self.omega, self.times
        durations = np.diff(times)
        slopes = np.diff(points, axis=0) / durations[:, None]
        n = durations.size
        growth = np.zeros((n, 2))  # D of each finite segment
        xi_end = points[-1].copy()  # ξ at rest on the final ZMP
        for i in range(n - 1, -1, -1):
            decay = math.exp(-omega * durations[i])
            growth[i] = (xi_end - points[i + 1] - slopes[i] / omega) * decay
            xi_end = points[i] + slopes[i] / omega + growth[i]
        decaying = np.zeros((n + 1, 2))  # E of each segment (the last: the final, constant ZMP)
        x = start.copy()
        for i in range(n):
            decaying[i] = x - points[i] - 0.5 * growth[i]
            e_plus, e_minus = math.exp(omega * durations[i]), math.exp(-omega * durations[i])
            x = points[i + 1] + 0.5 * growth[i] * e_plus + decaying[i] * e_minus
        decaying[n] = x - points[n]
        starts = times
        all_durations = np.append(durations, np.inf)
        all_slopes = np.vstack([slopes, np.zeros((1, 2))])
        all_growth = np.vstack([growth, np.zeros((1, 2))])
        return starts, all_durations, points, all_slopes, all_growth, decaying

    def _initial_velocity(self, points: np.ndarray, start: np.ndarray) -> np.ndarray:
        _, _, _, slopes, growth, decaying = self._solve(points, start)
        return slopes[0] + self.omega * (0.5 * growth[0] - decaying[0])

    # ------------------------------------------------------------------ sampling

    def horizontal(self, times: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position [m], velocity [m/s] and acceleration [m/s²] in the
        plane at ``times`` [s] (before the first waypoint: its position and
        initial velocity, no acceleration), (n, 2) each."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        starts, durations, zmp, slopes, growth, decaying = self._segments
        clamped = np.maximum(times, starts[0])
        index = np.clip(np.searchsorted(starts, clamped, side="right") - 1, 0, len(starts) - 1)
        tau = (clamped - starts[index])[:, None]
        omega = self.omega
        # D = 0 on the final segment: cap τ there so e^{ωτ} stays finite.
        e_plus = np.exp(omega * np.minimum(tau, np.where(np.isfinite(durations[index]), durations[index], 0.0)[:, None]))
        e_minus = np.exp(-omega * tau)
        half_growth, e = 0.5 * growth[index], decaying[index]
        zmp_now = zmp[index] + slopes[index] * tau
        position = zmp_now + half_growth * e_plus + e * e_minus
        velocity = slopes[index] + omega * (half_growth * e_plus - e * e_minus)
        acceleration = omega**2 * (position - zmp_now)
        before = times < starts[0]
        velocity[before] = self.initial_velocity
        acceleration[before] = 0.0
        return position, velocity, acceleration

    def zmp(self, times: Sequence[float] | np.ndarray) -> np.ndarray:
        """The ZMP path [m] at ``times`` [s], (n, 2)."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        return np.column_stack([np.interp(times, self.times, self.zmp_points[:, k]) for k in range(2)])

    def sample(self, times: Sequence[float] | np.ndarray) -> CentroidalReference:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        return level_reference(times, *self.horizontal(times), height=float(self.initial_com[2]))

    def heading_at(self, time: float) -> float | None:
        if self._heading is None or isinstance(self._heading, (int, float)):
            return self._heading
        return self._heading.heading_at(time)

    def yaw_rate_at(self, time: float) -> float:
        if self._heading is None or isinstance(self._heading, (int, float)):
            return super().yaw_rate_at(time)
        return self._heading.yaw_rate_at(time)


def level_reference(times: np.ndarray, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray,
                    *, height: float) -> CentroidalReference:
    """A CoM reference at constant ``height`` [m] from its horizontal motion at
    ``times`` [s]: ``position`` [m], ``velocity`` [m/s], ``acceleration``
    [m/s²], each (n, 2); no angular momentum."""
    n = times.size
    zeros = np.zeros((n, 1))
    return CentroidalReference(
        times,
        np.hstack([position, np.full((n, 1), height)]),
        np.hstack([velocity, zeros]),
        np.hstack([acceleration, zeros]),
        np.zeros((n, 3)),
    )
