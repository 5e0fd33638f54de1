"""Pass-through whole-body layer for the reduced centroidal model."""

from __future__ import annotations

from fractions import Fraction

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.interfaces.wbc import WholeBodyController
from layered_locomotion.messages import MpcSolution, PlannerOutput, RobotState, WbcCommand


def knot_in_effect(mpc: MpcSolution, *, tick: int, base_dt: float) -> int:
    """Index of the MPC knot whose force applies at ``tick``: the number of whole
    knots elapsed since the solution's tick (exact), capped at the last knot."""
    elapsed = Fraction(tick - mpc.tick) * Fraction(str(base_dt))
    index = int(elapsed / Fraction(str(mpc.knot_dt)))
    horizon = next(iter(mpc.corner_forces.values())).shape[0]
    return min(max(index, 0), horizon - 1)


class PassthroughWbc(WholeBodyController):
    """Sends the MPC's corner forces of the knot in effect, its footholds, and
    the plan's contact status at the current time."""

    def __init__(self, context: BuildContext) -> None:
        self.base_dt = context.base_dt

    def step(
        self, state: RobotState, plan: PlannerOutput, mpc: MpcSolution, *, tick: int, time: float
    ) -> WbcCommand:
        knot = knot_in_effect(mpc, tick=tick, base_dt=self.base_dt)
        return WbcCommand(
            tick=tick,
            corner_forces={name: forces[knot] for name, forces in mpc.corner_forces.items()},
            footholds=dict(mpc.footholds),
            contacts_active={name: plan.contact_plan.is_active(name, time) for name in mpc.corner_forces},
        )
