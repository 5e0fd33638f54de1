"""The centroidal optimal-control problem shared by the MPC variants.

The problem is written per unit mass (as in the reference implementation of
the nominal controller): forces are accelerations [m/s^2], linear momentum is
CoM velocity [m/s] and angular momentum is ``h_ang / m`` [m^2/s]. Conversion
to SI happens at the MPC's boundary.

Knots ``k = 0..N`` are ``Δ`` apart. For each contact ``c`` and corner ``j``::

    com[k+1] = com[k] + Δ vel[k]
    vel[k+1] = vel[k] + Δ (Σ Γ_ck f_cj[k] + g + d)
    L[k+1]   = L[k]   + Δ Σ Γ_ck (p_c[k] + R_ck r_j − com[k]) × f_cj[k]

where ``d`` is a constant force per unit mass assumed on the CoM (a
parameter: zero for the nominal controller), with a linearised friction cone
on every corner force (k < N), a box on the contact location in the nominal
foot frame at every knot where the contact is on the ground in a future
placement, and the cost of the nominal controller (CoM error, angular
momentum, contact deviation, corner-force symmetry, force rate of change and a
normal-force regulariser towards the contact's share of the weight).

Two transcriptions of this one problem (``mpc.formulation``):

* :class:`~layered_locomotion.centroidal.ocp_knots.KnotOcp` (``knots``): the
  published layout. CoM, velocity, angular momentum and every contact's
  location are decision variables at every knot, contact velocities at every
  interval, tied by the dynamics as equality constraints.
* :class:`~layered_locomotion.centroidal.ocp_condensed.CondensedOcp`
  (``condensed``): the states are eliminated by forward simulation of the
  same dynamics (they are expressions of the forces), and each future
  placement of a contact has one location variable instead of one per knot.
  A contact on the ground cannot move and a swinging contact exerts no force,
  so the optimum and the cost are those of ``knots``; the problem has about a
  third of the variables and no equality constraints.

Both expose the same attributes to extensions (``com``, ``vel``, ``angmom``,
``positions``, ``forces``, the parameters, :meth:`CentroidalOcp.total_force`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi
import numpy as np

from layered_locomotion.centroidal.dynamics import casadi_ops, centroidal_derivative
from layered_locomotion.centroidal.friction import linearized_cone
from layered_locomotion.messages import GRAVITY

if TYPE_CHECKING:
    from layered_locomotion.centroidal.prediction_model import PredictionModel

GRAVITY_NORM = float(-GRAVITY[2])

CONTACT_BOX_RELAXATION = 1e3
"""Half-width [m] of the box at knots where it does not apply (an unbounded box
written as a bound, so the constraint rows keep one sparsity)."""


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
        orientation: base roll, pitch, yaw error [rad] (``single_rigid_body`` only).
        angular_velocity: body angular velocity error [rad/s] (``single_rigid_body`` only).
    """

    com: tuple[float, float, float] = (1.0, 1.0, 2000.0)
    angular_momentum: float = 1e3
    contact_position: float = 1e3
    force_symmetry: float = 10.0
    force_rate: tuple[float, float, float] = (10.0, 10.0, 10.0)
    force: float = 10.0
    force_tangential: float = 0.0
    orientation: tuple[float, float, float] = (1e3, 1e3, 1e2)
    angular_velocity: tuple[float, float, float] = (10.0, 10.0, 10.0)


@dataclass(frozen=True)
class OcpContact:
    """A contact of the problem: its name and its corners in the foot frame [m], (n, 3)."""

    name: str
    corners: np.ndarray


@dataclass(frozen=True)
class ContactSchedule:
    """What the plan says of one contact at the knots, as the MPC samples it.

    Attributes:
        position0: measured contact location [m], (3,).
        active: (N+1,) 1 where the contact is on the ground.
        nominal: (N+1, 3) planned location of the current or next placement [m].
        rotation: (N+1, 3, 3) its orientation.
        placement: (N+1,) index of the placement in effect at each knot: 0 for
            the placement the contact is on now (or, while it swings, the one it
            left), 1, 2, ... for the following ones.
        weight_share: (N,) the contact's share of the weight at each interval.
    """

    position0: np.ndarray
    active: np.ndarray
    nominal: np.ndarray
    rotation: np.ndarray
    placement: np.ndarray
    weight_share: np.ndarray

    @property
    def landed(self) -> np.ndarray:
        """(N+1,) 1 where the contact is on the ground in a future placement."""
        return ((self.active > 0.5) & (self.placement > 0)).astype(float)


class CentroidalOcp(ABC):
    """Symbols and constraints of the centroidal problem, before compilation.

    Attributes exposed for extensions (all CasADi SX):
        com, vel: (3, N+1) CoM states (variables or expressions of the
            variables, depending on the transcription).
        model: the rotational prediction model (``mpc.model``).
        rotational: its state blocks, each (3, N+1) (``model.blocks``).
        angmom: (3, N+1) angular momentum about the CoM per unit mass (the
            centroidal model's state, the rigid body's ``R I ω / m``).
        positions[c]: (3, N+1) contact locations.
        forces[c]: list over corners of (3, N) forces (variables).
        active[c]: (1, N+1) contact status parameter (0/1).
        com_ref: (3, N+1) CoM reference parameter.
    """

    formulation = ""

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
        model: "PredictionModel | None" = None,
    ) -> None:
        if horizon < 1:
            raise ValueError("horizon must be at least one knot")
        self.builder = builder
        self.contacts = contacts
        self.horizon = horizon
        self.knot_dt = knot_dt
        self.weights = weights
        if model is None:
            from layered_locomotion.centroidal.prediction_model import CentroidalMomentumModel

            model = CentroidalMomentumModel()
        self.model = model
        n = horizon
        b = builder

        self.forces: dict[str, list[casadi.SX]] = {
            contact.name: [b.variable(f"force/{contact.name}/{j}", 3, n) for j in range(len(contact.corners))]
            for contact in contacts
        }
        self.com0 = b.parameter("com0", 3)
        self.vel0 = b.parameter("vel0", 3)
        self.com_ref = b.parameter("com_ref", 3, n + 1)
        model.declare_parameters(b, n)
        # Constant force per unit mass on the CoM assumed by the prediction
        # (zero for the nominal controller).
        self.disturbance = b.parameter("disturbance", 3)
        self.position0: dict[str, casadi.SX] = {}
        self.nominal: dict[str, casadi.SX] = {}
        self.rotation: dict[str, casadi.SX] = {}
        self.active: dict[str, casadi.SX] = {}
        self.weight_share: dict[str, casadi.SX] = {}
        for contact in contacts:
            name = contact.name
            self.position0[name] = b.parameter(f"position0/{name}", 3)
            self.nominal[name] = b.parameter(f"nominal/{name}", 3, n + 1)
            self.rotation[name] = b.parameter(f"rotation/{name}", 9, n + 1)
            self.active[name] = b.parameter(f"active/{name}", 1, n + 1)
            self.weight_share[name] = b.parameter(f"weight_share/{name}", 1, n)

        self.positions: dict[str, casadi.SX] = {}
        self.com, self.vel, self.rotational = self._transcribe()
        self.angmom = model.angular_momentum(self.rotational)
        for name, value in (("com", self.com), ("vel", self.vel), ("angmom", self.angmom),
                            *zip(model.blocks, self.rotational)):
            b.output(name, value)
        for contact in contacts:
            b.output(f"position/{contact.name}", self.positions[contact.name])
        self._friction_cones(friction)
        self._contact_box(np.asarray(box_lower, float), np.asarray(box_upper, float))
        self._cost(weights)

    # ------------------------------------------------------------------ transcription

    @abstractmethod
    def _transcribe(self) -> tuple[casadi.SX, casadi.SX, list[casadi.SX]]:
        """Create the state and contact-location symbols (filling
        ``self.positions``) and their dynamics; return ``com, vel`` and the
        rotational blocks (``self.model.blocks``)."""

    @abstractmethod
    def _contact_box(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """The contact-location box on future placements."""

    @abstractmethod
    def _contact_cost(self, weight: float) -> None:
        """The contact-location deviation cost."""

    def contact_values(self, name: str, schedule: ContactSchedule) -> dict[str, np.ndarray]:
        """Parameter values of contact ``name`` for one solve."""
        return {
            f"position0/{name}": schedule.position0,
            f"nominal/{name}": schedule.nominal.T,
            f"rotation/{name}": column_major_rotations(schedule.rotation),
            f"active/{name}": schedule.active[None, :],
            f"weight_share/{name}": schedule.weight_share[None, :],
        }

    def initial_guess(self, parameters: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Guess of the transcription's own variables (not the forces) when no
        previous solution exists."""
        return {}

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

    def momentum_rate(self, k: int, com: casadi.SX, vel: casadi.SX, positions: dict[str, casadi.SX]):
        """Centroidal dynamics at knot ``k`` from the given CoM, velocity and
        contact locations (per unit mass)."""
        corner_positions, corner_forces, corner_status = [], [], []
        for contact in self.contacts:
            name = contact.name
            rotation = self.rotation_at(name, k)
            for j, corner in enumerate(contact.corners):
                corner_positions.append(positions[name] + casadi.mtimes(rotation, casadi.DM(corner)))
                corner_forces.append(self.forces[name][j][:, k])
                corner_status.append(self.active[name][0, k])
        return centroidal_derivative(
            com, vel, corner_positions, corner_forces, corner_status,
            mass=1.0, external_force=self.disturbance, ops=casadi_ops(),
        )

    def box_rows(self, name: str, error: casadi.SX, applies: casadi.SX, lower: np.ndarray, upper: np.ndarray) -> None:
        """``lower <= error <= upper`` where ``applies`` is 1, unbounded (a
        :data:`CONTACT_BOX_RELAXATION` box) where it is 0."""
        relax = (1 - applies) * CONTACT_BOX_RELAXATION
        self.builder.constrain(error - casadi.DM(lower) + relax, lower=0.0, family="contact_box")
        self.builder.constrain(error - casadi.DM(upper) - relax, upper=0.0, family="contact_box")

    # ------------------------------------------------------------------ shared pieces

    def _friction_cones(self, friction: float) -> None:
        cone = casadi.DM(linearized_cone(friction))
        for contact in self.contacts:
            for k in range(self.horizon):
                rotated = casadi.mtimes(cone, self.rotation_at(contact.name, k).T)
                for force in self.forces[contact.name]:
                    self.builder.constrain(casadi.mtimes(rotated, force[:, k]), upper=0.0, family="friction_cone")

    def _cost(self, weights: OcpWeights) -> None:
        b = self.builder
        for axis in range(3):
            b.add_least_squares(self.com[axis, :] - self.com_ref[axis, :], weights.com[axis])
        self.model.add_cost(b, self.rotational, weights)
        self._contact_cost(weights.contact_position)
        for contact in self.contacts:
            name = contact.name
            forces = self.forces[name]
            mean_force = sum(forces[1:], forces[0]) / len(forces)
            share = GRAVITY_NORM * self.weight_share[name] / len(forces)
            for force in forces:
                if len(forces) > 1:
                    b.add_least_squares(force - mean_force, weights.force_symmetry)
                if self.horizon > 1:
                    rate = force[:, 1:] - force[:, :-1]
                    for axis in range(3):
                        b.add_least_squares(rate[axis, :], weights.force_rate[axis])
                b.add_least_squares(force[2, :] - share, weights.force)
                if weights.force_tangential > 0:
                    for k in range(self.horizon):
                        local = casadi.mtimes(self.rotation_at(name, k).T, force[:, k])
                        b.add_least_squares(local[:2], weights.force_tangential)


def column_major_rotations(rotations: np.ndarray) -> np.ndarray:
    """(K, 3, 3) rotations -> (9, K), each column a rotation flattened column
    by column (CasADi's ``reshape`` order)."""
    return rotations.transpose(0, 2, 1).reshape(len(rotations), 9).T


def contact_schedule(
    contact_plan: Any,
    name: str,
    times: np.ndarray,
    *,
    time: float,
    active: np.ndarray,
    position0: np.ndarray,
    weight_share: np.ndarray,
) -> ContactSchedule:
    """Sample a contact plan at the knot times [s] (see :class:`ContactSchedule`;
    ``active`` is the plan's contact status at those times)."""
    indices, _ = contact_plan.phase_indices(name, times)
    phases = contact_plan.phases[name]
    current = contact_plan.active_phase(name, time)
    current_index = -1 if current is None else next(i for i, phase in enumerate(phases) if phase is current)
    # Future placements numbered 1, 2, ... in the order the knots reach them
    # (the phase index never decreases along increasing times).
    landed = (np.asarray(active) > 0.5) & (indices != current_index)
    placement = np.zeros(len(times), dtype=int)
    reached = indices[landed]
    if reached.size:
        placement[landed] = np.cumsum(np.concatenate(([True], reached[1:] != reached[:-1])))
    positions, rotations = contact_plan.placement_arrays(name)
    return ContactSchedule(
        position0=np.asarray(position0, float),
        active=active,
        nominal=positions[indices],
        rotation=rotations[indices],
        placement=placement,
        weight_share=np.asarray(weight_share, float),
    )
