"""Config of the walk planner whose CoM comes from placo's walk pattern generator (light)."""

from __future__ import annotations

from fractions import Fraction
from typing import Literal

from pydantic import NonNegativeFloat, PositiveFloat, model_validator

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.planning.walk_planner_config import WalkPlannerConfig


class PlacoWalkPlannerConfig(WalkPlannerConfig):
    """The ``walk`` planner's walk (the same options, footsteps, timings,
    contact plan and swings) with the CoM reference of placo's
    ``WalkPatternGenerator``: a linear inverted pendulum with piecewise
    constant CoM jerk, planned once at reset by a QP that keeps the ZMP in the
    support polygon at every knot and tracks the support's centre (the stance
    sole, moved ``zmp_inset`` inwards, in single support; the feet's middle
    in double support), and stops the CoM at rest over the final feet.

    Attributes:
        knot_dt: period of the pendulum's knots [s]; placo makes every
            support a whole number of knots, so ``swing_duration``,
            ``double_support_s`` and ``shift_s`` must be multiples of it (the
            supports then last what the ``walk`` planner's do), the last two
            at least two knots (placo's single supports start a knot before
            lift-off, see :meth:`~layered_locomotion.planning.placo_walk.PlacoWalkPlanner.parameters`).
        zmp_margin: the ZMP kept this far inside each sole's rectangle [m].
        zmp_reference_weight: weight of the ZMP's tracking of the support's centre.

    ``step_adjustment`` is not available: placo's plan is not replanned.
    """

    kind: Literal["placo_walk"] = "placo_walk"  # type: ignore[assignment]
    knot_dt: PositiveFloat = 0.05
    zmp_margin: NonNegativeFloat = 0.005
    zmp_reference_weight: PositiveFloat = 0.1

    def knots_in(self, duration: float) -> Fraction:
        """``duration`` [s] in knots, exactly (floats read as their shortest decimal)."""
        return Fraction(str(duration)) / Fraction(str(self.knot_dt))

    @property
    def single_support_timesteps(self) -> int:
        """Knots per single support (``swing_duration / knot_dt``, whole by validation)."""
        return int(self.knots_in(self.swing_duration))

    @model_validator(mode="after")
    def _no_step_adjustment(self) -> "PlacoWalkPlannerConfig":
        if self.step_adjustment:
            raise ValueError("step_adjustment is not available with placo_walk (its CoM plan is not replanned)")
        return self

    @model_validator(mode="after")
    def _whole_knots(self) -> "PlacoWalkPlannerConfig":
        for name, least in (("swing_duration", 1), ("double_support_s", 2), ("shift_s", 2)):
            knots = self.knots_in(getattr(self, name))
            if knots.denominator != 1:
                raise ValueError(
                    f"{name} = {getattr(self, name)} s is {float(knots):.3f} knots of knot_dt = {self.knot_dt} s: "
                    "placo would round it, so the walk's timings would drift; make it a whole number of knots"
                )
            if knots < least:
                raise ValueError(f"{name} = {getattr(self, name)} s is under {least} knots of knot_dt = {self.knot_dt} s")
        return self

    def build(self, context: BuildContext):
        from layered_locomotion.planning.placo_walk import PlacoWalkPlanner

        return PlacoWalkPlanner(self, context)
