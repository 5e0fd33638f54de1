"""Config of the nominal centroidal MPC (light: imports no CasADi)."""

from __future__ import annotations

from typing import Literal

from layered_locomotion.centroidal.mpc_config import CentroidalMpcConfig
from layered_locomotion.config.layer import BuildContext


class NominalMpcConfig(CentroidalMpcConfig):
    """The nominal centroidal MPC: the published controller, unchanged.

    Decision variables: CoM, CoM velocity and angular momentum over N+1 knots,
    contact locations and velocities, per-corner forces over N knots. See
    :mod:`layered_locomotion.centroidal.ocp` for the problem.
    """

    kind: Literal["nominal"] = "nominal"

    def build(self, context: BuildContext):
        from layered_locomotion_plugins.mpc.nominal.controller import NominalMpc

        return NominalMpc(self, context)
