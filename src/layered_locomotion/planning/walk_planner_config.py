"""Config of the walk planner for biped robots (light)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat, PositiveInt, model_validator

from layered_locomotion.config.layer import BuildContext, LayerConfig, StrictModel


class FootstepEntry(StrictModel):
    """One step of a ``footsteps`` list: where ``foot`` lands, in the start
    frame (origin at the feet's midpoint at reset, x along the heading then,
    y to its left, on the ground).

    Attributes:
        foot: the foot that steps.
        x, y: its contact frame's origin [m]. yaw: its sole's yaw [rad].
    """

    foot: Literal["left", "right"]
    x: float
    y: float
    yaw: float = 0.0


def step_problem(landing: FootstepEntry, stance: FootstepEntry, *, max_step_length: float,
                 max_step_yaw: float, min_step_width: float) -> str | None:
    """What is wrong with stepping onto ``landing`` while standing on
    ``stance`` (the other foot), or ``None``: in the stance sole's frame the
    landing foot must be at most ``max_step_length`` [m] ahead or behind, at
    least ``min_step_width`` [m] to its own side, and turned at most
    ``max_step_yaw`` [rad] from it."""
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    dx, dy = landing.x - stance.x, landing.y - stance.y
    ahead, aside = c * dx + s * dy, -s * dx + c * dy
    side = 1.0 if landing.foot == "left" else -1.0
    turn = math.remainder(landing.yaw - stance.yaw, math.tau)
    if abs(ahead) > max_step_length:
        return (f"the {landing.foot} foot lands {ahead:.3f} m ahead of the {stance.foot} foot, "
                f"more than max_step_length = {max_step_length} m")
    if side * aside < min_step_width:
        return (f"the {landing.foot} foot lands {side * aside:.3f} m to the {landing.foot} of the {stance.foot} foot, "
                f"less than min_step_width = {min_step_width} m")
    if abs(turn) > max_step_yaw:
        return (f"the {landing.foot} foot turns {turn:.3f} rad from the {stance.foot} foot, "
                f"more than max_step_yaw = {max_step_yaw} rad")
    return None


class WalkPlannerConfig(LayerConfig):
    """A walk of a two-footed robot from a velocity command (forward speed
    and yaw rate) or onto a list of footsteps.

    Step length is ``forward_speed (swing_duration + double_support_s)``: each
    step puts the swinging foot that far ahead of the other one (the first
    step half of a stride, the last one level with the other foot, so the
    robot ends standing with its feet side by side). Footholds keep each
    foot's lateral offset from the feet's midpoint at reset. With a
    ``yaw_rate`` the walk's frame turns ``yaw_rate (swing_duration +
    double_support_s)`` per step (an arc; the soles and the base heading
    follow, see :func:`~layered_locomotion.planning.walk_pattern.commanded_footholds`).

    Attributes:
        forward_speed: mean walking speed along the heading at reset [m/s].
        yaw_rate: turning rate while walking [rad/s] (positive: to the left).
        footsteps: the steps to make instead of a velocity command (with it
            ``forward_speed``, ``yaw_rate``, ``steps`` and ``first_swing``
            are not given); alternating feet, each within the step limits of
            the foot it stands on (:func:`step_problem`).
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
        max_step_yaw: largest yaw between a landing foot and the stance
            foot [rad].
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
        min_step_width: least lateral distance between the feet [m] (step
            adjustment, ``footsteps``).
        adjustment_deadline_s: [s].
    """

    kind: Literal["walk"] = "walk"
    forward_speed: float = Field(0.2, ge=0.0)
    yaw_rate: float = 0.0
    footsteps: tuple[FootstepEntry, ...] | None = Field(None, min_length=1)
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
    max_step_yaw: PositiveFloat = 0.4
    step_adjustment: bool = False
    adjustment_threshold: PositiveFloat = 0.03
    max_adjustment: PositiveFloat = 0.15
    min_step_width: PositiveFloat = 0.15
    adjustment_deadline_s: NonNegativeFloat = 0.1

    @property
    def step_length(self) -> float:
        """Distance [m] a step puts the swinging foot ahead of the other one."""
        return self.forward_speed * (self.swing_duration + self.double_support_s)

    @property
    def step_yaw(self) -> float:
        """Turn [rad] of the walk's frame per step."""
        return self.yaw_rate * (self.swing_duration + self.double_support_s)

    @property
    def step_count(self) -> int:
        """Steps of the walk: the listed ones, else ``steps``."""
        return len(self.footsteps) if self.footsteps is not None else self.steps

    def step_limits(self) -> dict[str, float]:
        """Keyword arguments of :func:`step_problem`."""
        return {"max_step_length": self.max_step_length, "max_step_yaw": self.max_step_yaw,
                "min_step_width": self.min_step_width}

    @model_validator(mode="after")
    def _footsteps_feasible(self) -> "WalkPlannerConfig":
        if self.footsteps is None:
            return self
        command = sorted({"forward_speed", "yaw_rate", "steps", "first_swing"} & self.model_fields_set)
        if command:
            raise ValueError(f"footsteps is a list of steps to make: {', '.join(command)} cannot be given with it")
        for index, (before, entry) in enumerate(zip(self.footsteps, self.footsteps[1:]), start=1):
            if entry.foot == before.foot:
                raise ValueError(f"footsteps[{index}]: the {entry.foot} foot steps twice in a row (feet alternate)")
            problem = step_problem(entry, before, **self.step_limits())
            if problem is not None:
                raise ValueError(f"footsteps[{index}]: {problem}")
        return self

    @model_validator(mode="after")
    def _step_fits(self) -> "WalkPlannerConfig":
        if abs(self.step_yaw) > self.max_step_yaw:
            raise ValueError(
                f"yaw_rate {self.yaw_rate} rad/s over a step of swing_duration + double_support_s = "
                f"{self.swing_duration + self.double_support_s} s turns {self.step_yaw:.3f} rad per step, "
                f"more than max_step_yaw = {self.max_step_yaw} rad"
            )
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
