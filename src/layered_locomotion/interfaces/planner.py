"""Trajectory planner interface."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import numpy as np

from layered_locomotion.messages import PlannerOutput, RobotState


class TrajectoryPlanner(ABC):
    """Produces the contact sequence, nominal footholds and CoM reference."""

    def initial_plan(self) -> PlannerOutput | None:
        """The plan at t = 0 if it does not depend on a measured state, else ``None``.

        Simulation backends may use it to place the robot (e.g. feet on their
        first footholds) before the first measurement exists.
        """
        return None

    def reset(self, *, initial_state: RobotState) -> None:
        """Prepare for a new run starting from ``initial_state``."""

    def run_summary(self, log: Mapping[str, np.ndarray]) -> dict[str, Any]:
        """Entries this planner adds to a run's summary (``summary.json``),
        computed from the recorded time series ``log`` (name -> array, first
        axis time); none by default."""
        return {}

    @abstractmethod
    def step(self, state: RobotState, *, tick: int, time: float) -> PlannerOutput:
        """Plan from the measured ``state`` at ``time`` [s] (= tick * base_dt)."""
