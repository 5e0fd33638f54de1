"""Config of the standing planner (light)."""

from __future__ import annotations

from typing import Literal

from pydantic import PositiveFloat

from layered_locomotion.config.layer import BuildContext, LayerConfig
from layered_locomotion.config.robot import Vector3


class StandPlannerConfig(LayerConfig):
    """Every contact stays where it is at the start; the CoM reference is constant.

    Attributes:
        com_offset: added to the initial CoM to get the reference [m], world frame.
        com_height: if set, the reference CoM height above the mean initial
            contact height [m] (replaces the initial height; the offset still applies).
    """

    kind: Literal["stand"] = "stand"
    com_offset: Vector3 = (0.0, 0.0, 0.0)
    com_height: PositiveFloat | None = None

    def build(self, context: BuildContext):
        from layered_locomotion.planning.stand_planner import StandPlanner

        return StandPlanner(self, context)
