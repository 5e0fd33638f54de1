"""Pass-through whole-body layer for the reduced centroidal model."""

from __future__ import annotations

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.interfaces.wbc import WholeBodyController
from layered_locomotion.messages import MpcSolution, PlannerOutput, RobotState, WbcCommand


class PassthroughWbc(WholeBodyController):
    """Sends the MPC's corner forces of the knot in effect, its footholds, and
    the plan's contact status at the current time."""

    def __init__(self, context: BuildContext) -> None:
        self.base_dt = context.base_dt

    def step(
        self, state: RobotState, plan: PlannerOutput, mpc: MpcSolution, *, tick: int, time: float
    ) -> WbcCommand:
        knot = mpc.knot_in_effect(tick=tick, base_dt=self.base_dt)
        return WbcCommand(
            tick=tick,
            corner_forces={name: forces[knot] for name, forces in mpc.corner_forces.items()},
            footholds=dict(mpc.footholds),
            contacts_active={name: plan.contact_plan.is_active(name, time) for name in mpc.corner_forces},
        )
