"""Light config shared by centroidal MPC plugins (no CasADi import)."""

from __future__ import annotations

from typing import Any

from pydantic import Field, PositiveFloat, PositiveInt, model_validator

from layered_locomotion.config.layer import LayerConfig, StrictModel
from layered_locomotion.config.robot import Vector3

DEFAULT_IPOPT_OPTIONS: dict[str, Any] = {
    "print_time": False,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.linear_solver": "mumps",
}
"""nlpsol options used with IPOPT unless the config sets ``solver_options``."""


class MpcWeightsConfig(StrictModel):
    """Cost weights of the nominal centroidal MPC (per-unit-mass quantities);
    defaults are the reference implementation's."""

    com: Vector3 = (1.0, 1.0, 2000.0)
    angular_momentum: PositiveFloat = 1e3
    contact_position: PositiveFloat = 1e3
    force_symmetry: float = Field(10.0, ge=0)
    force_rate: Vector3 = (10.0, 10.0, 10.0)
    force: float = Field(10.0, ge=0)


class CentroidalMpcConfig(LayerConfig):
    """Options common to centroidal MPCs.

    Attributes:
        horizon_knots: number of prediction intervals N.
        knot_dt: time between knots Δ [s].
        friction: friction coefficient of the cones (``None``: the robot's).
        contact_box_lower, contact_box_upper: bounds of the contact location
            in the nominal foot frame [m]; zeros disable step adjustment.
        weights: cost weights.
        solver: CasADi ``nlpsol`` plugin name (``ipopt``, ``sqpmethod``, ``fatrop``...).
        solver_options: options given to ``nlpsol`` as they are (merged over
            the defaults for IPOPT: silent, MUMPS).
        warm_start: start each solve from the previous solution shifted.
    """

    horizon_knots: PositiveInt = 12
    knot_dt: PositiveFloat = 0.1
    friction: PositiveFloat | None = None
    contact_box_lower: Vector3 = (-0.05, -0.05, 0.0)
    contact_box_upper: Vector3 = (0.05, 0.05, 0.0)
    weights: MpcWeightsConfig = Field(default_factory=MpcWeightsConfig)
    solver: str = "ipopt"
    solver_options: dict[str, Any] = Field(default_factory=dict)
    warm_start: bool = True

    @model_validator(mode="after")
    def _check_box(self) -> "CentroidalMpcConfig":
        for axis, (low, high) in enumerate(zip(self.contact_box_lower, self.contact_box_upper)):
            if low > high:
                raise ValueError(
                    f"contact_box_lower[{axis}] = {low} exceeds contact_box_upper[{axis}] = {high}"
                )
        return self

    def nlpsol_options(self) -> dict[str, Any]:
        """Options handed to ``casadi.nlpsol``."""
        base = dict(DEFAULT_IPOPT_OPTIONS) if self.solver == "ipopt" else {}
        base.update(self.solver_options)
        return base
