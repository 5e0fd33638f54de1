"""Swing-foot trajectories."""

from __future__ import annotations

import functools
import struct

import numpy as np

from layered_locomotion.messages import FootTrajectory, SwingSample
from layered_locomotion.planning.exact_memo import ExactMemo

__all__ = ["ShiftedSwing", "SwingSample", "SwingTrajectory", "quintic_blend"]


def quintic_blend(s: float) -> tuple[float, float, float]:
    """Quintic 0 -> 1 on s in [0, 1] with zero slope and curvature at both ends:
    value and its first two derivatives with respect to s."""
    s = min(max(s, 0.0), 1.0)
    value = 10 * s**3 - 15 * s**4 + 6 * s**5
    first = 30 * s**2 - 60 * s**3 + 30 * s**4
    second = 60 * s - 180 * s**2 + 120 * s**3
    return value, first, second


HERMITES_KEPT = 256
"""Coefficient sets :func:`_hermite` keeps before it empties its store."""

_hermites: ExactMemo[np.ndarray] = ExactMemo(HERMITES_KEPT)


def _hermite(duration: float, p0: float, v0: float, p1: float, v1: float) -> np.ndarray:
    """Coefficients ``c`` of ``p(τ) = Σ c_i τ^i`` on [0, duration] with the given
    end positions and velocities and zero end accelerations (read only).

    Kept per exact inputs (their bits, so ``-0.0`` is not ``0.0``): a planner
    rebuilds the swing of a foot at every call with the same vertical ends,
    times and top, and the solve gives the same numbers again."""
    key = struct.pack("5d", duration, p0, v0, p1, v1)
    return _hermites.get(key, lambda: _solve_hermite(duration, p0, v0, p1, v1))


def _solve_hermite(duration: float, p0: float, v0: float, p1: float, v1: float) -> np.ndarray:
    """:func:`_hermite`'s coefficients, solved."""
    T = duration
    matrix = np.array([[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]])
    rhs = np.array([p1 - p0 - v0 * T, v1 - v0, 0.0])
    c3, c4, c5 = np.linalg.solve(matrix, rhs)
    coefficients = np.array([p0, v0, 0.0, c3, c4, c5])
    coefficients.setflags(write=False)
    return coefficients


def _evaluate(c: np.ndarray, tau: float) -> tuple[float, float, float]:
    position = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))))
    velocity = c[1] + tau * (2 * c[2] + tau * (3 * c[3] + tau * (4 * c[4] + tau * 5 * c[5])))
    acceleration = 2 * c[2] + tau * (6 * c[3] + tau * (12 * c[4] + tau * 20 * c[5]))
    return position, velocity, acceleration


def _evaluate_position(c: list[float], tau: float) -> float:
    """:func:`_evaluate`'s position on Python floats."""
    return c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))))


class SwingTrajectory(FootTrajectory):
    """Foot path from lift-off to touchdown (swing duration ``T``).

    Vertical: up to ``top`` during the first ``rise_fraction`` of the swing,
    level at ``top``, and down during the last ``fall_fraction``; rise and
    fall are quintics with zero acceleration at their ends. The foot leaves the
    ground at ``lift_velocity`` upwards and meets it at ``touchdown_velocity``
    downwards (0 by default). ``top`` is ``apex`` above the higher of the two
    end points and ``obstacle_height`` (e.g. the highest ground along the path
    plus the foot's radius).

    Horizontal: a quintic blend (zero velocity and acceleration at its ends)
    over ``[move_start T, move_end T]`` of the swing.

    The defaults (rise and fall 0.5, move over the whole swing) are the plain
    swing: apex at mid-swing. Over a step a planner can make the foot rise
    before it moves towards the edge and finish moving before it comes down.
    Position, velocity and acceleration are continuous inside the swing.
    Outside [start, end] the foot rests at the ends with zero velocity.

    Args:
        start_time, end_time: lift-off and touchdown times [s].
        start, end: lift-off and touchdown positions [m].
        apex: clearance above the higher end point (or the obstacle) [m].
        obstacle_height: lowest height [m] the foot must clear (``None``: none).
        lift_velocity, touchdown_velocity: vertical speeds at the ends [m/s] (>= 0).
        rise_fraction, fall_fraction: in (0, 1], summing to at most 1.
        move_start, move_end: 0 <= move_start < move_end <= 1.
    """

    def __init__(
        self,
        *,
        start_time: float,
        end_time: float,
        start: np.ndarray,
        end: np.ndarray,
        apex: float,
        obstacle_height: float | None = None,
        lift_velocity: float = 0.0,
        touchdown_velocity: float = 0.0,
        rise_fraction: float = 0.5,
        fall_fraction: float = 0.5,
        move_start: float = 0.0,
        move_end: float = 1.0,
    ) -> None:
        if not end_time > start_time:
            raise ValueError("swing must end after it starts")
        if not (0.0 < rise_fraction <= 1.0 and 0.0 < fall_fraction <= 1.0 and rise_fraction + fall_fraction <= 1.0 + 1e-12):
            raise ValueError(f"rise and fall fractions must lie in (0, 1] and sum to at most 1, got {rise_fraction}, {fall_fraction}")
        if not 0.0 <= move_start < move_end <= 1.0:
            raise ValueError(f"need 0 <= move_start < move_end <= 1, got {move_start}, {move_end}")
        if lift_velocity < 0 or touchdown_velocity < 0:
            raise ValueError("lift and touchdown speeds must be non-negative")
        self.start_time, self.end_time = start_time, end_time
        self.start, self.end = np.asarray(start, float), np.asarray(end, float)
        highest = max(self.start[2], self.end[2])
        if obstacle_height is not None:
            highest = max(highest, float(obstacle_height))
        self.top = highest + apex
        duration = end_time - start_time
        self._rise_time, self._fall_time = rise_fraction * duration, fall_fraction * duration
        self._move_start, self._move_time = move_start * duration, (move_end - move_start) * duration
        self._rise = _hermite(self._rise_time, self.start[2], lift_velocity, self.top, 0.0)
        self._fall = _hermite(self._fall_time, self.top, 0.0, self.end[2], -touchdown_velocity)

    def sample(self, time: float) -> SwingSample:
        duration = self.end_time - self.start_time
        value, first, second = quintic_blend((time - self.start_time - self._move_start) / self._move_time)
        delta = self.end - self.start
        position = self.start + value * delta
        velocity = first / self._move_time * delta
        acceleration = second / self._move_time**2 * delta
        tau = min(max(time - self.start_time, 0.0), duration)
        if tau < self._rise_time:
            z = _evaluate(self._rise, tau)
        elif tau < duration - self._fall_time:
            z = (self.top, 0.0, 0.0)
        else:
            z = _evaluate(self._fall, tau - (duration - self._fall_time))
        position[2], velocity[2], acceleration[2] = z
        if not self.start_time <= time <= self.end_time:
            velocity[:] = 0.0
            acceleration[:] = 0.0
        return SwingSample(position, velocity, acceleration)


    def positions_at(self, times: list[float]) -> list[tuple[float, float, float]]:
        """:meth:`sample`'s positions [m] at ``times`` [s] (x, y, z each), on
        Python floats: the same operations, without the velocities and
        accelerations (quicker for the many points of a path)."""
        duration = self.end_time - self.start_time
        (start_x, start_y, _), (end_x, end_y, _) = self.start.tolist(), self.end.tolist()
        delta_x, delta_y = end_x - start_x, end_y - start_y
        rise, fall, top = self._rise.tolist(), self._fall.tolist(), float(self.top)
        level_end = duration - self._fall_time
        positions = []
        for time in times:
            value = quintic_blend((time - self.start_time - self._move_start) / self._move_time)[0]
            tau = min(max(time - self.start_time, 0.0), duration)
            if tau < self._rise_time:
                z = _evaluate_position(rise, tau)
            elif tau < level_end:
                z = top
            else:
                z = _evaluate_position(fall, tau - level_end)
            positions.append((start_x + value * delta_x, start_y + value * delta_y, z))
        return positions


class ShiftedSwing(FootTrajectory):
    """A swing whose touchdown moved by ``offset`` [m] after it started (a
    step adjustment): ``base`` plus ``offset`` blended in over the whole swing
    (the horizontal blend's quintic, zero rate at both ends), so the foot
    lands at ``base.end + offset``.

    Args:
        base: the swing as planned at lift-off.
        offset: move of the touchdown point [m], (3,).
    """

    def __init__(self, base: SwingTrajectory, offset: np.ndarray) -> None:
        self.base = base
        self.offset = np.asarray(offset, dtype=float)
        if not isinstance(base, SwingTrajectory):
            raise TypeError(f"a shifted swing needs a SwingTrajectory, got {type(base).__name__}")
        self.start_time, self.end_time = base.start_time, base.end_time
        self.end = base.end + self.offset

    def sample(self, time: float) -> SwingSample:
        position, velocity, acceleration = self.base.sample(time)
        duration = self.end_time - self.start_time
        value, first, second = quintic_blend((time - self.start_time) / duration)
        inside = self.start_time <= time <= self.end_time
        return SwingSample(
            position + value * self.offset,
            velocity + (first / duration * self.offset if inside else 0.0),
            acceleration + (second / duration**2 * self.offset if inside else 0.0),
        )


def swing_path(swing: SwingTrajectory, *, samples: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Times (n,) [s] and foot positions (n, 3) [m] along a swing, lift-off
    and touchdown excluded (the foot is on the ground there)."""
    times = _inner_times(swing.start_time, swing.end_time, samples)
    if type(swing) is SwingTrajectory:
        return times, np.array(swing.positions_at(times.tolist()))
    return times, np.array([swing.sample(float(t)).position for t in times])


@functools.lru_cache(maxsize=64)
def _inner_times(start_time: float, end_time: float, samples: int) -> np.ndarray:
    """``samples`` times [s] evenly inside (start_time, end_time), read only;
    kept: the variants of one swing, and that swing at later planner calls,
    are sampled at the same times."""
    times = np.linspace(start_time, end_time, samples + 2)[1:-1]
    times.setflags(write=False)
    return times


def swing_clearance(swing: SwingTrajectory, ground, *, samples: int = 24) -> float:
    """Least height [m] of the foot above the ground under it along ``swing``
    (lift-off and touchdown excluded); negative where the path goes into it.

    Args:
        ground: vectorised ground height ``ground(x, y)`` [m] (arrays in, array out).
    """
    _, points = swing_path(swing, samples=samples)
    return float(np.min(points[:, 2] - np.asarray(ground(points[:, 0], points[:, 1]), float)))
