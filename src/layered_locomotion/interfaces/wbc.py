"""Whole-body controller interface."""

from __future__ import annotations

from abc import ABC, abstractmethod

from layered_locomotion.messages import MpcSolution, PlannerOutput, RobotState, WbcCommand


class WholeBodyController(ABC):
    """Turns the MPC's contact forces and the plan into a command for the robot."""

    fallback_count: int = 0

    def reset(self, *, initial_state: RobotState) -> None:
        """Prepare for a new run."""

    @abstractmethod
    def step(
        self,
        state: RobotState,
        plan: PlannerOutput,
        mpc: MpcSolution,
        *,
        tick: int,
        time: float,
    ) -> WbcCommand:
        """Compute the command from the measured state, the plan and the MPC output."""
