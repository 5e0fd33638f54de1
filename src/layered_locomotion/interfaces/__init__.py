"""Abstract layer interfaces. Every layer has ``reset(...)`` and
``step(..., tick=, time=)``; time is passed in, never read from a clock."""

from layered_locomotion.interfaces.mpc import CentroidalMpc
from layered_locomotion.interfaces.planner import TrajectoryPlanner
from layered_locomotion.interfaces.sim import SimulationBackend
from layered_locomotion.interfaces.wbc import WholeBodyController

__all__ = ["CentroidalMpc", "SimulationBackend", "TrajectoryPlanner", "WholeBodyController"]
