"""The centroidal optimal-control problem shared by the MPC variants.

The problem is written per unit mass (as in the reference implementation of
the nominal controller): forces are accelerations [m/s^2], linear momentum is
CoM velocity [m/s] and angular momentum is ``h_ang / m`` [m^2/s]. Conversion
to SI happens at the MPC's boundary.

Knots ``k = 0..N`` are ``Δ`` apart. For each contact ``c`` and corner ``j``::

    com[k+1] = com[k] + Δ vel[k]
    vel[k+1] = vel[k] + Δ (Σ Γ_ck f_cj[k] + g + d)
    L[k+1]   = L[k]   + Δ Σ Γ_ck (p_c[k] + R_ck r_j − com[k]) × f_cj[k]
    p_c[k+1] = p_c[k] + Δ (1 − Γ_ck) v_c[k]

where ``d`` is a constant force per unit mass assumed on the CoM (a
parameter: zero for the nominal controller), with a linearised friction cone on every corner force (k < N), a box on the
contact location in the nominal foot frame at every knot where the contact is
on the ground, and the cost of the nominal controller (CoM error, angular
momentum, contact deviation, corner-force symmetry, force rate of change and a
normal-force regulariser towards the contact's share of the weight).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from layered_locomotion.centroidal.dynamics import casadi_ops, centroidal_derivative
from layered_locomotion.centroidal.friction import linearized_cone
from layered_locomotion.messages import GRAVITY

GRAVITY_NORM = float(-GRAVITY[2])


@dataclass(frozen=True)
class OcpWeights:
    """Cost weights (per-unit-mass quantities).

    Attributes:
        com: CoM position error, per axis.
        angular_momentum: angular momentum (per unit mass) error.
        contact_position: contact location deviation from the nominal foothold.
        force_symmetry: corner-force deviation from the contact's mean corner force.
        force_rate: change of each corner force between knots, per axis.
        force: normal corner force deviation from the contact's share of the weight.
        force_tangential: corner force components along the contact plane
            (0 in the published controller; a small weight removes the
            internal forces between contacts that the cost leaves free).
    """

    com: tuple[float, float, float] = (1.0, 1.0, 2000.0)
    angular_momentum: float = 1e3
    contact_position: float = 1e3
    force_symmetry: float = 10.0
    force_rate: tuple[float, float, float] = (10.0, 10.0, 10.0)
    force: float = 10.0
    force_tangential: float = 0.0


@dataclass(frozen=True)
class OcpContact:
    """A contact of the problem: its name and its corners in the foot frame [m], (n, 3)."""

    name: str
    corners: np.ndarray


class CentroidalOcp:
    """Symbols and constraints of the centroidal problem, before compilation.

    Attributes exposed for extensions (all CasADi SX):
        com, vel, angmom: (3, N+1) states.
        positions[c]: (3, N+1) contact locations; velocities[c]: (3, N).
        forces[c]: list over corners of (3, N) forces.
        active[c]: (1, N+1) contact status parameter (0/1).
        com_ref: (3, N+1) CoM reference parameter.
    """

    def __init__(
        self,
        builder,
        *,
        contacts: list[OcpContact],
        horizon: int,
        knot_dt: float,
        friction: float,
        box_lower: np.ndarray,
        box_upper: np.ndarray,
        weights: OcpWeights,
    ) -> None:
        if horizon < 1:
            raise ValueError("horizon must be at least one knot")
        self.builder = builder
        self.contacts = contacts
        self.horizon = horizon
        self.knot_dt = knot_dt
        n = horizon
        b = builder

        self.com = b.variable("com", 3, n + 1)
        self.vel = b.variable("vel", 3, n + 1)
        self.angmom = b.variable("angmom", 3, n + 1)
        self.positions: dict[str, casadi.SX] = {}
        self.velocities: dict[str, casadi.SX] = {}
        self.forces: dict[str, list[casadi.SX]] = {}
        for contact in contacts:
            self.positions[contact.name] = b.variable(f"position/{contact.name}", 3, n + 1)
            self.velocities[contact.name] = b.variable(f"velocity/{contact.name}", 3, n)
            self.forces[contact.name] = [
                b.variable(f"force/{contact.name}/{j}", 3, n) for j in range(len(contact.corners))
            ]

        self.com0 = b.parameter("com0", 3)
        self.vel0 = b.parameter("vel0", 3)
        self.angmom0 = b.parameter("angmom0", 3)
        self.com_ref = b.parameter("com_ref", 3, n + 1)
        self.angmom_ref = b.parameter("angmom_ref", 3, n + 1)
        # Constant force per unit mass on the CoM assumed by the prediction
        # (zero for the nominal controller).
        self.disturbance = b.parameter("disturbance", 3)
        self.position0: dict[str, casadi.SX] = {}
        self.nominal: dict[str, casadi.SX] = {}
        self.rotation: dict[str, casadi.SX] = {}
        self.active: dict[str, casadi.SX] = {}
        self.weight_share: dict[str, casadi.SX] = {}
        self.landed: dict[str, casadi.SX] = {}  # 1 where on the ground in a future placement
        for contact in contacts:
            name = contact.name
            self.position0[name] = b.parameter(f"position0/{name}", 3)
            self.nominal[name] = b.parameter(f"nominal/{name}", 3, n + 1)
            self.rotation[name] = b.parameter(f"rotation/{name}", 9, n + 1)
            self.active[name] = b.parameter(f"active/{name}", 1, n + 1)
            self.weight_share[name] = b.parameter(f"weight_share/{name}", 1, n)
            self.landed[name] = b.parameter(f"landed/{name}", 1, n + 1)

        self._dynamics()
        self._friction_cones(friction)
        self._contact_box(np.asarray(box_lower, float), np.asarray(box_upper, float))
        self._cost(weights)

    # ------------------------------------------------------------------ helpers

    def rotation_at(self, name: str, k: int) -> casadi.SX:
        return casadi.reshape(self.rotation[name][:, k], 3, 3)

    def total_force(self, k: int) -> casadi.SX:
        """Σ Γ f at knot ``k`` (per unit mass)."""
        total = casadi.SX.zeros(3, 1)
        for contact in self.contacts:
            for force in self.forces[contact.name]:
                total = total + self.active[contact.name][0, k] * force[:, k]
        return total

    # ------------------------------------------------------------------ pieces

    def _dynamics(self) -> None:
        b, dt, ops = self.builder, self.knot_dt, casadi_ops()
        b.equal(self.com[:, 0], self.com0)
        b.equal(self.vel[:, 0], self.vel0)
        b.equal(self.angmom[:, 0], self.angmom0)
        for contact in self.contacts:
            b.equal(self.positions[contact.name][:, 0], self.position0[contact.name])
        for k in range(self.horizon):
            corner_positions, corner_forces, corner_status = [], [], []
            for contact in self.contacts:
                name = contact.name
                rotation = self.rotation_at(name, k)
                for j, corner in enumerate(contact.corners):
                    corner_positions.append(
                        self.positions[name][:, k] + casadi.mtimes(rotation, casadi.DM(corner))
                    )
                    corner_forces.append(self.forces[name][j][:, k])
                    corner_status.append(self.active[name][0, k])
            rate = centroidal_derivative(
                self.com[:, k],
                self.vel[:, k],
                corner_positions,
                corner_forces,
                corner_status,
                mass=1.0,
                external_force=self.disturbance,
                ops=ops,
            )
            b.equal(self.com[:, k + 1], self.com[:, k] + dt * rate.com_velocity)
            b.equal(self.vel[:, k + 1], self.vel[:, k] + dt * rate.linear_momentum_rate)
            b.equal(self.angmom[:, k + 1], self.angmom[:, k] + dt * rate.angular_momentum_rate)
            for contact in self.contacts:
                name = contact.name
                b.equal(
                    self.positions[name][:, k + 1],
                    self.positions[name][:, k]
                    + dt * (1 - self.active[name][0, k]) * self.velocities[name][:, k],
                )

    def _friction_cones(self, friction: float) -> None:
        cone = casadi.DM(linearized_cone(friction))
        for contact in self.contacts:
            for k in range(self.horizon):
                rotated = casadi.mtimes(cone, self.rotation_at(contact.name, k).T)
                for force in self.forces[contact.name]:
                    self.builder.constrain(casadi.mtimes(rotated, force[:, k]), upper=0.0)

    def _contact_box(self, lower: np.ndarray, upper: np.ndarray) -> None:
        # Only on future placements: a swinging foot may be far from its next
        # foothold, and a foot already on the ground cannot move (its measured
        # position may differ slightly from the plan, e.g. sunk into a soft
        # floor). Other knots get an unbounded (big) box.
        big = 1e3
        for contact in self.contacts:
            name = contact.name
            for k in range(1, self.horizon + 1):
                error = casadi.mtimes(
                    self.rotation_at(name, k).T, self.positions[name][:, k] - self.nominal[name][:, k]
                )
                relax = (1 - self.landed[name][0, k]) * big
                self.builder.constrain(error - casadi.DM(lower) + relax, lower=0.0)
                self.builder.constrain(error - casadi.DM(upper) - relax, upper=0.0)

    def _cost(self, weights: OcpWeights) -> None:
        b = self.builder
        for axis in range(3):
            b.add_cost(weights.com[axis] * casadi.sumsqr(self.com[axis, :] - self.com_ref[axis, :]))
        b.add_cost(weights.angular_momentum * casadi.sumsqr(self.angmom - self.angmom_ref))
        for contact in self.contacts:
            name = contact.name
            forces = self.forces[name]
            b.add_cost(weights.contact_position * casadi.sumsqr(self.positions[name] - self.nominal[name]))
            mean_force = sum(forces[1:], forces[0]) / len(forces)
            share = GRAVITY_NORM * self.weight_share[name] / len(forces)
            for force in forces:
                b.add_cost(weights.force_symmetry * casadi.sumsqr(force - mean_force))
                if self.horizon > 1:
                    rate = force[:, 1:] - force[:, :-1]
                    for axis in range(3):
                        b.add_cost(weights.force_rate[axis] * casadi.sumsqr(rate[axis, :]))
                b.add_cost(weights.force * casadi.sumsqr(force[2, :] - share))
                if weights.force_tangential > 0:
                    for k in range(self.horizon):
                        local = casadi.mtimes(self.rotation_at(name, k).T, force[:, k])
                        b.add_cost(weights.force_tangential * casadi.sumsqr(local[:2]))
