"""The nominal centroidal MPC: the shared problem with nothing added."""

from __future__ import annotations

from layered_locomotion.centroidal.mpc_base import OcpMpc


class NominalMpc(OcpMpc):
    """Nominal centroidal MPC (per-corner forces, step adjustment, IPOPT)."""

    problem_name = "nominal_mpc"
