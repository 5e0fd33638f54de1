"""Simulation backend interface."""

from __future__ import annotations

from abc import ABC, abstractmethod

from layered_locomotion.messages import PlannerOutput, RobotState, WbcCommand


class SimulationBackend(ABC):
    """Advances the world by one period of its own and measures the robot."""

    @abstractmethod
    def reset(self, *, plan: PlannerOutput | None = None) -> RobotState:
        """Put the robot in its initial state (tick 0) and return the measurement.

        ``plan`` is the planner's first output when the initial state depends on
        it (e.g. feet on their first footholds); backends may ignore it.
        """

    @abstractmethod
    def step(self, command: WbcCommand, *, tick: int, time: float) -> RobotState:
        """Advance from ``tick`` by one sim period applying ``command``; return the
        state measured at the end of the period (stamped with its tick)."""

    def close(self) -> None:
        """Release resources (viewers, renderers)."""

    def warning_counts(self) -> dict[str, int]:
        """Warnings the simulator raised during the run, name -> count (only the
        ones that occurred); the run's result and ``summary.json`` report them."""
        return {}
