"""CoM reference from a velocity command (forward, lateral speed, yaw rate)."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from layered_locomotion.messages import CentroidalReference, ComTrajectory
from layered_locomotion.planning.exact_memo import ExactMemo

KEPT_VALUES = 256
"""Values :func:`numpy_cos_sin` and :func:`numpy_exp` keep before they empty their store."""

_kept: ExactMemo[tuple[float, ...]] = ExactMemo(KEPT_VALUES)


def _kept_value(kind: str, value: float, compute) -> tuple[float, ...]:
    # Keyed by the exact value and its sign (-0.0 is not 0.0 to sin).
    return _kept.get((kind, value, math.copysign(1.0, value)), lambda: compute(value))


def numpy_cos_sin(angle: float) -> tuple[float, float]:
    """``float(np.cos(angle)), float(np.sin(angle))`` [rad], kept per exact
    angle: a planner asks for those of the same heading at every call."""
    return _kept_value("cos_sin", angle, lambda a: (float(np.cos(a)), float(np.sin(a))))


def numpy_exp(value: float) -> float:
    """``float(np.exp(value))``, kept per exact value like :func:`numpy_cos_sin`."""
    return _kept_value("exp", value, lambda v: (float(np.exp(v)),))[0]


class HeightProfile(ComTrajectory):
    """A CoM height (or any scalar, e.g. the base pitch) moving to ``target``
    as a critically damped second-order system from ``height`` and
    ``velocity`` at ``start_time``:

        z(τ) = z* + (e0 + (ż0 + ω e0) τ) exp(−ω τ),   e0 = z0 − z*,

    with ``ω = 4 / settle_s`` (91 % of a step after ``settle_s``). Restarted
    by each planner call from the previous profile's height and velocity, the
    reference is continuous in position and velocity whatever the targets, and
    converges to a constant target (a zero-velocity quintic restarted at every
    call would hardly move: it leaves its start point with zero slope).
    Only ``z`` is meaningful; x and y are 0. Before ``start_time``: ``height``.

    Args:
        start_time [s], height [m], velocity [m/s], target [m], settle_s [s].
    """

    def __init__(self, *, start_time: float, height: float, velocity: float, target: float, settle_s: float) -> None:
        if not settle_s > 0:
            raise ValueError("settle_s must be positive")
        self.start_time, self.height, self.velocity = float(start_time), float(height), float(velocity)
        self.target, self.rate = float(target), 4.0 / settle_s

    @classmethod
    def constant(cls, height: float) -> "HeightProfile":
        return cls(start_time=0.0, height=height, velocity=0.0, target=height, settle_s=1.0)

    def state(self, time: float) -> tuple[float, float]:
        """Height [m] and vertical velocity [m/s] at ``time``."""
        if time < self.start_time:
            return self.height, 0.0
        tau, w, e0 = time - self.start_time, self.rate, self.height - self.target
        b = self.velocity + w * e0
        decay = math.exp(-w * tau)
        return self.target + (e0 + b * tau) * decay, (b - w * (e0 + b * tau)) * decay

    def sample(self, times) -> CentroidalReference:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        tau = np.maximum(times - self.start_time, 0.0)
        w, e0 = self.rate, self.height - self.target
        b = self.velocity + w * e0
        decay = np.exp(-w * tau)
        position = np.zeros((len(times), 3))
        velocity = np.zeros((len(times), 3))
        acceleration = np.zeros((len(times), 3))
        position[:, 2] = self.target + (e0 + b * tau) * decay
        velocity[:, 2] = (b - w * (e0 + b * tau)) * decay
        acceleration[:, 2] = (-2 * w * b + w * w * (e0 + b * tau)) * decay
        before = times < self.start_time
        velocity[before, 2] = acceleration[before, 2] = 0.0
        return CentroidalReference(times, position, velocity, acceleration, np.zeros((len(times), 3)))


class VelocityCommandTrajectory(ComTrajectory):
    """The CoM moving at a constant body-frame velocity while the heading turns
    at a constant rate, from ``origin`` at ``start_time``; the height follows
    ``height`` (a spline of time). Horizontal motion has the closed form

        ψ(τ) = ψ0 + ω τ,   ṗ_xy = R(ψ) v_body,   p̈_xy = ω ẑ × ṗ_xy.

    Before ``start_time`` the reference rests at ``origin``.

    Args:
        start_time: [s]. origin: CoM position at start_time [m] (x, y used).
        heading: ψ0 [rad]. body_velocity: (v_forward, v_lateral) [m/s].
        yaw_rate: ω [rad/s]. height: CoM height over time (z of a
            :class:`HeightProfile` or any :class:`ComTrajectory`).
        path_offset: horizontal offset ``e`` [m] from ``origin`` to the
            commanded path; the reference converges to it as
            ``e (1 − exp(−k τ))`` on top of the motion above, ``k = path_rate`` [1/s].
        pitch: base pitch reference over time [rad] (a :class:`HeightProfile`
            used as a scalar profile), for :meth:`pitch_at`; ``None``: level.
    """

    def __init__(
        self,
        *,
        start_time: float,
        origin: np.ndarray,
        heading: float,
        body_velocity: tuple[float, float],
        yaw_rate: float,
        height: ComTrajectory,
        path_offset: np.ndarray | None = None,
        path_rate: float = 0.0,
        pitch: HeightProfile | None = None,
    ) -> None:
        self.start_time = start_time
        self.origin = np.asarray(origin, float)
        self.heading = heading
        self.vx, self.vy = body_velocity
        self.yaw_rate = yaw_rate
        self.height = height
        self.path_offset = None if path_offset is None else np.asarray(path_offset, float)[:2]
        self.path_rate = float(path_rate)
        self.pitch = pitch

    def heading_at(self, time: float) -> float:
        """Commanded heading ψ at ``time`` [rad] (ψ0 before ``start_time``): the
        base heading the plan asks for."""
        return self.heading + self.yaw_rate * max(time - self.start_time, 0.0)

    def pitch_at(self, time: float) -> float:
        """Base pitch reference at ``time`` [rad] (positive: nose down), 0 without a profile."""
        return 0.0 if self.pitch is None else self.pitch.state(time)[0]

    def yaw_rate_at(self, time: float) -> float:
        """Commanded yaw rate at ``time`` [rad/s] (0 before ``start_time``)."""
        return self.yaw_rate if time >= self.start_time else 0.0

    def horizontal(self, times: Sequence[float] | np.ndarray) -> np.ndarray:
        """CoM x, y [m] at ``times``, (n, 2) (the part of :meth:`sample` a
        foothold heuristic needs, without building a reference)."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        tau = np.maximum(times - self.start_time, 0.0)
        psi0, omega = self.heading, self.yaw_rate
        if abs(omega) > 1e-9:
            psi = psi0 + omega * tau
            sin_integral, cos_integral = (np.sin(psi) - np.sin(psi0)) / omega, (np.cos(psi0) - np.cos(psi)) / omega
        else:
            sin_integral, cos_integral = tau * np.cos(psi0), tau * np.sin(psi0)
        xy = np.empty((len(times), 2))
        xy[:, 0] = self.origin[0] + self.vx * sin_integral - self.vy * cos_integral
        xy[:, 1] = self.origin[1] + self.vx * cos_integral + self.vy * sin_integral
        if self.path_offset is not None and self.path_rate > 0:
            xy += (1.0 - np.exp(-self.path_rate * tau))[:, None] * self.path_offset
        return xy

    def horizontal_xy(self, times: Sequence[float]) -> list[tuple[float, float]]:
        """:meth:`horizontal` as pairs of floats (x, y) [m]: the same
        operations, the sines, cosines and exponentials still numpy's on the
        whole array of times (the values :meth:`horizontal` rounds to), the
        rest on Python floats (quicker for the few times a planner asks for)."""
        if not len(times):
            return []
        psi0, omega = self.heading, self.yaw_rate
        tau = np.maximum(np.asarray(times, dtype=float) - self.start_time, 0.0)
        origin_x, origin_y = self.origin[:2].tolist()
        vx, vy = float(self.vx), float(self.vy)
        path = self.path_offset is not None and self.path_rate > 0
        offset_x, offset_y = self.path_offset.tolist() if path else (0.0, 0.0)
        decays = np.exp(-self.path_rate * tau).tolist() if path else None
        if abs(omega) > 1e-9:
            psi = psi0 + omega * tau
            sin_integrals = ((np.sin(psi) - np.sin(psi0)) / omega).tolist()
            cos_integrals = ((np.cos(psi0) - np.cos(psi)) / omega).tolist()
            points = [
                (origin_x + vx * si - vy * ci, origin_y + vx * ci + vy * si)
                for si, ci in zip(sin_integrals, cos_integrals)
            ]
            if not path:
                return points
            return [(x + (1.0 - d) * offset_x, y + (1.0 - d) * offset_y) for (x, y), d in zip(points, decays)]
        # Straight: the integrals are tau cos ψ0 and tau sin ψ0.
        cos0, sin0 = numpy_cos_sin(psi0)
        taus = tau.tolist()
        if not path:
            return [(origin_x + vx * (t * cos0) - vy * (t * sin0), origin_y + vx * (t * sin0) + vy * (t * cos0)) for t in taus]
        return [
            (
                origin_x + vx * (t * cos0) - vy * (t * sin0) + (1.0 - d) * offset_x,
                origin_y + vx * (t * sin0) + vy * (t * cos0) + (1.0 - d) * offset_y,
            )
            for t, d in zip(taus, decays)
        ]

    def horizontal_velocity(self, time: float) -> np.ndarray:
        """CoM velocity x, y [m/s] at ``time``, (2,): :meth:`sample`'s,
        without the rest of a reference (:meth:`horizontal_velocity_xy`)."""
        return np.array(self.horizontal_velocity_xy(time))

    def horizontal_velocity_xy(self, time: float) -> tuple[float, float]:
        """:meth:`horizontal_velocity` as two floats: :meth:`sample`'s
        operations on Python floats (numpy's ``cos``, ``sin`` and ``exp``,
        whose values a one-element array would give)."""
        tau = max(time - self.start_time, 0.0)
        moving = 1.0 if time >= self.start_time else 0.0
        psi = self.heading + self.yaw_rate * tau
        cos, sin = numpy_cos_sin(psi)
        velocity_x = moving * (self.vx * cos - self.vy * sin)
        velocity_y = moving * (self.vx * sin + self.vy * cos)
        if self.path_offset is not None and self.path_rate > 0:
            rate = self.path_rate * numpy_exp(-self.path_rate * tau)
            offset_x, offset_y = self.path_offset.tolist()
            velocity_x, velocity_y = velocity_x + rate * offset_x, velocity_y + rate * offset_y
        return velocity_x, velocity_y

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
        if self.path_offset is not None and self.path_rate > 0:
            k, decay = self.path_rate, np.exp(-self.path_rate * tau)
            position[:, :2] += (1.0 - decay)[:, None] * self.path_offset
            velocity[:, :2] += (k * decay)[:, None] * self.path_offset
            acceleration[:, :2] -= (k * k * decay)[:, None] * self.path_offset
        vertical = self.height.sample(times)
        position[:, 2] = vertical.com_position[:, 2]
        velocity[:, 2] = vertical.com_velocity[:, 2]
        acceleration[:, 2] = vertical.com_acceleration[:, 2]
        return CentroidalReference(times, position, velocity, acceleration, np.zeros((len(times), 3)))
