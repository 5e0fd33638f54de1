"""Config of the adaptive stable centroidal MPC (light: imports no CasADi)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat

from layered_locomotion.centroidal.mpc_config import CentroidalMpcConfig
from layered_locomotion.config.layer import BuildContext


class StableMpcConfig(CentroidalMpcConfig):
    """The paper's reformulation of the centroidal MPC.

    The defaults are the humanoid experiments' (Fig. 1). The quadruped
    configs (Aliengo, Table I) use the authors' quadruped gains
    ``k1 = (1, 1, 10)``, ``k2 = (1, 4, 10)``, ``adaptation_gain = 10`` and
    hard constraints (``soft_constraints = False``); with the humanoid gains
    the payload estimate hardly moves within a trial (docs/mpc.md,
    "Quadruped"). ``predict_with_estimate`` and ``feedback_weight`` are not
    in the paper's formulation: they are ablations, off by default.

    Attributes:
        k1, k2: (shared with every centroidal MPC, see ``CentroidalMpcConfig``)
            the gains of the coordinates change and feedback [1/s].
        stability_knots: ``first`` enforces the stability constraints at the
            first predicted step only; ``horizon`` at every knot.
        angular_momentum_constraint: ``contraction`` (‖η(k+1)‖ <= ‖η(k)‖),
            ``norm_bound`` (‖η(k+1)‖ <= ᾱ), or ``none``.
        angular_momentum_bound: ᾱ, bound on ‖η‖ = ‖h_ang‖ / m [m^2/s] with
            ``model: centroidal``.
        base_motion_bound: ᾱ with ``model: single_rigid_body``, where η is
            (roll, pitch, Euler rates) [rad, rad/s]; the default is the
            authors' quadruped code's ‖η‖² <= 30.
        soft_constraints: stability constraints with non-negative slacks
            penalised linearly by ``slack_weight`` (else hard).
        slack_weight: weight of the slacks.
        adaptation_gain: γ in θ̂̇ = γ z2 (the paper: 1).
        predict_with_estimate: the prediction model includes the current
            estimate θ̂ as a constant force on the CoM, so the predicted
            closed loop is the paper's ż2 = −k2 z2 + ν; ``False`` predicts with
            the nominal (θ = 0) dynamics.
        feedback_weight: weight on ‖ν‖², the deviation of the applied
            aggregate force from the adaptive feedback u_n, at the knots where
            the stability constraints apply (0: not penalised).
    """

    kind: Literal["stable"] = "stable"
    stability_knots: Literal["first", "horizon"] = "horizon"
    angular_momentum_constraint: Literal["contraction", "norm_bound", "none"] = "norm_bound"
    angular_momentum_bound: PositiveFloat = 0.3
    base_motion_bound: PositiveFloat = 30.0**0.5
    soft_constraints: bool = True
    slack_weight: PositiveFloat = 1e3
    adaptation_gain: NonNegativeFloat = 1.0
    predict_with_estimate: bool = False
    feedback_weight: float = Field(0.0, ge=0)

    def build(self, context: BuildContext):
        from layered_locomotion_plugins.mpc.stable.controller import StableMpc

        return StableMpc(self, context)
