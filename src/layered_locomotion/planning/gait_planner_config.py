"""Config of the periodic-gait planner for legged robots (light)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat

from layered_locomotion.config.layer import BuildContext, LayerConfig


class GaitPlannerConfig(LayerConfig):
    """Periodic gait driven by a velocity command.

    Attributes:
        gait: phase pattern (``trot``: diagonal pairs half a cycle apart).
        frequency: gait frequency [Hz].
        duty_factor: fraction of a cycle each foot is on the ground.
        start_time: the robot stands until then [s].
        forward_speed, lateral_speed: commanded body-frame velocity [m/s].
        yaw_rate: commanded turning rate [rad/s].
        com_height: CoM height above the mean foothold height [m]; ``None``
            keeps the initial one.
        swing_apex: foot clearance above the higher end of a swing [m].
        capture_gain: gain of the capture-point term ``√(h/g) (v − v_cmd)`` of
            the foothold heuristic (0: pure Raibert).
        horizon_s: how far ahead footholds are planned [s] (at least the MPC horizon).
        height_blend_s: time over which the CoM height moves to a new target [s].
    """

    kind: Literal["gait"] = "gait"
    gait: Literal["trot"] = "trot"
    frequency: PositiveFloat = 2.0
    duty_factor: float = Field(0.6, gt=0.0, lt=1.0)
    start_time: NonNegativeFloat = 0.5
    forward_speed: float = 0.0
    lateral_speed: float = 0.0
    yaw_rate: float = 0.0
    com_height: PositiveFloat | None = None
    swing_apex: NonNegativeFloat = 0.08
    capture_gain: NonNegativeFloat = 1.0
    horizon_s: PositiveFloat = 1.0
    height_blend_s: PositiveFloat = 0.5

    def build(self, context: BuildContext):
        from layered_locomotion.planning.gait_planner import GaitPlanner

        return GaitPlanner(self, context)
