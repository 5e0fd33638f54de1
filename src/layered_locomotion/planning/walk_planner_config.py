"""Config of the straight-walk planner for biped robots (light)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat, PositiveInt, model_validator

from layered_locomotion.config.layer import BuildContext, LayerConfig


class WalkPlannerConfig(LayerConfig):
    """A straight walk of a two-footed robot from a forward speed command.

    Step length is ``forward_speed (swing_duration + double_support_s)``: each
    step puts the swinging foot that far ahead of the other one (the first
    step half of a stride, the last one level with the other foot, so the
    robot ends standing with its feet side by side). Footholds keep each
    foot's lateral offset from the feet's midpoint at reset.

    Attributes:
        forward_speed: mean walking speed along the heading at reset [m/s].
        swing_duration: single support, the time a foot is in the air [s].
        double_support_s: both feet on the ground between steps [s].
        steps: number of steps (the last brings the feet side by side).
        first_swing: the foot that lifts first.
        start_time: the robot stands until then [s].
        shift_s: time over which the ZMP moves onto the first stance foot
            before the first step and back between the feet after the last [s].
        swing_apex: sole height above the ground at mid-swing [m].
        zmp_inset: ZMP offset from the stance sole's centre towards the feet's
            midline [m] (less sway, less margin inside the sole).
        com_height: CoM height above the feet at reset [m]; ``None`` keeps the
            measured one. Sets the pendulum's ω = √(g / height).
        max_step_length: largest step length accepted [m].
        step_adjustment: move footsteps after a push. In single support,
            when the measured divergent component of motion ``ξ = c + ċ/ω``
            is more than ``adjustment_threshold`` off the reference's, the
            swinging foot's touchdown and every later footstep move by that
            offset grown to touchdown (``δ e^{ω (t_touchdown − t)}``: where the
            unchanged stance ZMP takes ξ), at most ``max_adjustment`` and
            keeping the feet ``min_step_width`` apart sideways; the CoM
            reference is replanned from the measured CoM and velocity.
            Not later than ``adjustment_deadline_s`` before touchdown.
        adjustment_threshold: [m]. max_adjustment: [m] per step.
        min_step_width: least lateral distance between the feet [m].
        adjustment_deadline_s: [s].
    """

    kind: Literal["walk"] = "walk"
    forward_speed: float = Field(0.2, ge=0.0)
    swing_duration: PositiveFloat = 0.6
    double_support_s: PositiveFloat = 0.2
    steps: PositiveInt = 10
    first_swing: Literal["left", "right"] = "right"
    start_time: NonNegativeFloat = 1.0
    shift_s: PositiveFloat = 0.6
    swing_apex: PositiveFloat = 0.05
    zmp_inset: NonNegativeFloat = 0.0
    com_height: PositiveFloat | None = None
    max_step_length: PositiveFloat = 0.4
    step_adjustment: bool = False
    adjustment_threshold: PositiveFloat = 0.03
    max_adjustment: PositiveFloat = 0.15
    min_step_width: PositiveFloat = 0.15
    adjustment_deadline_s: NonNegativeFloat = 0.1

    @property
    def step_length(self) -> float:
        """Distance [m] a step puts the swinging foot ahead of the other one."""
        return self.forward_speed * (self.swing_duration + self.double_support_s)

    @model_validator(mode="after")
    def _step_fits(self) -> "WalkPlannerConfig":
        if self.step_length > self.max_step_length:
            raise ValueError(
                f"forward_speed {self.forward_speed} m/s over a step of swing_duration + double_support_s = "
                f"{self.swing_duration + self.double_support_s} s makes {self.step_length:.3f} m steps, "
                f"more than max_step_length = {self.max_step_length} m"
            )
        return self

    def build(self, context: BuildContext):
        from layered_locomotion.planning.walk_planner import WalkPlanner

        return WalkPlanner(self, context)
