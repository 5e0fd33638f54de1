"""Disturbances applied by the simulation backend (unknown to the controllers)."""

from __future__ import annotations

from pydantic import NonNegativeFloat

from layered_locomotion.config.layer import StrictModel
from layered_locomotion.config.robot import Vector3


class ScenarioConfig(StrictModel):
    """What the world does to the robot.

    Attributes:
        com_force: constant force on the CoM [N], world frame, unknown to the controllers.
        com_force_start_s: time the force is switched on [s].
    """

    com_force: Vector3 = (0.0, 0.0, 0.0)
    com_force_start_s: NonNegativeFloat = 0.0
