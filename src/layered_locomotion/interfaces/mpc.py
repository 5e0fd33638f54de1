"""Centroidal MPC interface, with the shared fallback on solver failure."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import replace
from fractions import Fraction

import numpy as np

from layered_locomotion.exceptions import SolverError
from layered_locomotion.messages import (
    MpcSolution,
    PlannerOutput,
    RobotState,
    SolverStats,
    shift_knots,
    whole_knots,
)


def shift_solution(previous: MpcSolution, *, knots: int, tick: int, status: str) -> MpcSolution:
    """The previous solution advanced by ``knots`` (last knot repeated): the
    documented fallback when a solve fails.

    Args:
        previous: last successful (or fallback) solution.
        knots: number of knots elapsed since ``previous`` was computed.
        tick: tick of the failed solve.
        status: the failed solver's status, kept in the stats.
    """

    def shift(array: np.ndarray) -> np.ndarray:
        return shift_knots(array, knots)

    return replace(
        previous,
        tick=tick,
        corner_forces={k: shift(v) for k, v in previous.corner_forces.items()},
        contact_positions={k: shift(v) for k, v in previous.contact_positions.items()},
        com_position=shift(previous.com_position),
        com_velocity=shift(previous.com_velocity),
        angular_momentum=shift(previous.angular_momentum),
        stats=SolverStats(success=False, status=status, iterations=0, solve_time_s=0.0),
        fallback=True,
    )


class CentroidalMpc(ABC):
    """A centroidal MPC: from the measured state and the plan, contact forces
    over a horizon and adjusted footholds.

    Subclasses implement :meth:`solve` and raise :class:`SolverError` when the
    solver fails. :meth:`step` then applies the fallback: the previous solution
    shifted by the knots elapsed since it was made (``MpcSolution.fallback`` is
    set and the scheduler counts it). If no previous solution exists the
    :class:`SolverError` propagates.
    """

    def __init__(self) -> None:
        self._previous: MpcSolution | None = None
        self._previous_time: float = 0.0
        self.fallback_count = 0

    def reset(self, *, initial_state: RobotState) -> None:
        """Forget previous solutions (warm starts, fallbacks)."""
        self._previous = None
        self.fallback_count = 0

    @abstractmethod
    def solve(
        self, state: RobotState, plan: PlannerOutput, *, tick: int, time: float
    ) -> MpcSolution:
        """Solve the MPC problem from ``state`` at ``time`` [s]."""

    def step(self, state: RobotState, plan: PlannerOutput, *, tick: int, time: float) -> MpcSolution:
        try:
            solution = self.solve(state, plan, tick=tick, time=time)
        except SolverError as error:
            if self._previous is None:
                raise
            elapsed = Fraction(str(time)) - Fraction(str(self._previous_time))
            knots = whole_knots(elapsed, self._previous.knot_dt)
            solution = shift_solution(self._previous, knots=knots, tick=tick, status=error.status)
            self.fallback_count += 1
            # Keep the time origin of the solution we shifted from.
            self._previous = solution
            self._previous_time = self._previous_time + knots * self._previous.knot_dt
            return solution
        self._previous = solution
        self._previous_time = time
        return solution
