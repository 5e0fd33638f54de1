"""The condensed transcription of the centroidal problem (``formulation: condensed``).

The same problem as :mod:`~layered_locomotion.centroidal.ocp_knots`, with

* the states eliminated: CoM, velocity and angular momentum at knot ``k`` are
  expressions of the initial state and the forces before ``k`` (forward
  simulation of the same Euler dynamics), so there are no dynamics rows;
* one location variable per *future placement* of each contact (at most
  ``max_placements`` within the horizon) instead of a location per knot and
  a velocity per interval. A contact on the ground cannot move, and while it
  swings its location enters nothing (``Γ = 0``), so this loses nothing.

The deviation cost of a placement is the knot formulation's at every knot
that holds its location (its knots on the ground, and the first knot after
them, where the knot formulation's location is still the placement's while
its nominal is already the next one), and the knots held at the measured
location keep their (constant) cost, so optimum and optimal cost equal the
knot formulation's.
"""

from __future__ import annotations

import casadi
import numpy as np

from layered_locomotion.centroidal.ocp import CentroidalOcp, ContactSchedule, column_major_rotations
from layered_locomotion.exceptions import SolverError


class CondensedOcp(CentroidalOcp):
    """Single-shooting transcription with one location per future placement.

    Args:
        max_placements: future placements per contact the problem can hold
            within the horizon; a plan with more raises :class:`SolverError`
            at solve time (``mpc.max_placements``).
    """

    formulation = "condensed"

    def __init__(self, builder, *, max_placements: int = 2, **kwargs) -> None:
        if max_placements < 1:
            raise ValueError("max_placements must be at least 1")
        self.max_placements = max_placements
        super().__init__(builder, **kwargs)

    def _transcribe(self):
        b, n, dt, slots = self.builder, self.horizon, self.knot_dt, self.max_placements
        self.footholds: dict[str, casadi.SX] = {}
        self.slot_of: dict[str, casadi.SX] = {}
        self.slot_nominal: dict[str, casadi.SX] = {}
        self.slot_rotation: dict[str, casadi.SX] = {}
        self.slot_hold: dict[str, casadi.SX] = {}
        self.slot_used: dict[str, casadi.SX] = {}
        self.fixed: dict[str, casadi.SX] = {}
        for contact in self.contacts:
            name = contact.name
            self.footholds[name] = b.variable(f"foothold/{name}", 3, slots)
            self.slot_of[name] = b.parameter(f"slot_of/{name}", slots, n + 1)
            self.slot_nominal[name] = b.parameter(f"slot_nominal/{name}", 3, slots)
            self.slot_rotation[name] = b.parameter(f"slot_rotation/{name}", 9, slots)
            self.slot_hold[name] = b.parameter(f"slot_hold/{name}", slots, n + 1)
            self.slot_used[name] = b.parameter(f"slot_used/{name}", 1, slots)
            self.fixed[name] = b.parameter(f"fixed/{name}", 1, n + 1)
            in_slot = self.slot_of[name]
            stay = 1 - casadi.sum1(in_slot)
            self.positions[name] = (
                casadi.mtimes(self.position0[name], stay) + casadi.mtimes(self.footholds[name], in_slot)
            )
        com, vel, rotational = [self.com0], [self.vel0], [list(self.model.initial)]
        for k in range(n):
            rate = self.momentum_rate(k, com[k], vel[k], {c: p[:, k] for c, p in self.positions.items()})
            com.append(com[k] + dt * rate.com_velocity)
            vel.append(vel[k] + dt * rate.linear_momentum_rate)
            derivatives = self.model.rate(rotational[k], rate.angular_momentum_rate)
            rotational.append([value + dt * derivative for value, derivative in zip(rotational[k], derivatives)])
        blocks = [casadi.horzcat(*[knot[i] for knot in rotational]) for i in range(len(self.model.blocks))]
        return casadi.horzcat(*com), casadi.horzcat(*vel), blocks

    def _contact_box(self, lower: np.ndarray, upper: np.ndarray) -> None:
        for contact in self.contacts:
            name = contact.name
            for s in range(self.max_placements):
                rotation = casadi.reshape(self.slot_rotation[name][:, s], 3, 3)
                error = casadi.mtimes(rotation.T, self.footholds[name][:, s] - self.slot_nominal[name][:, s])
                self.box_rows(name, error, self.slot_used[name][0, s], lower, upper)

    def _contact_cost(self, weight: float) -> None:
        b = self.builder
        for contact in self.contacts:
            name = contact.name
            ones = casadi.DM.ones(1, self.horizon + 1)
            for s in range(self.max_placements):
                # The knot formulation's deviation at every knot that holds this
                # placement's location (its knots on the ground and the knot after).
                deviation = casadi.mtimes(self.footholds[name][:, s], ones) - self.nominal[name]
                b.add_least_squares(deviation * casadi.repmat(self.slot_hold[name][s, :], 3, 1), weight)
                # An unused placement stays at its nominal (keeps the variable determined).
                unused = 1 - self.slot_used[name][0, s]
                b.add_least_squares(unused * (self.footholds[name][:, s] - self.slot_nominal[name][:, s]), weight)
            # Knots held at the measured location: a constant, kept so the
            # optimal cost equals the knot formulation's.
            deviation = casadi.mtimes(self.position0[name], ones) - self.nominal[name]
            b.add_least_squares(deviation * casadi.repmat(self.fixed[name], 3, 1), weight)

    def contact_values(self, name: str, schedule: ContactSchedule) -> dict[str, np.ndarray]:
        values = super().contact_values(name, schedule)
        slots, n = self.max_placements, self.horizon
        placement = schedule.placement
        count = int(placement.max(initial=0))
        if count > slots:
            raise SolverError(
                f"contact {name!r} has {count} future placements within the horizon; "
                f"the problem holds {slots} (raise mpc.max_placements)",
                problem="condensed_ocp", status="too_many_placements",
            )
        on_ground = schedule.active > 0.5
        # While swinging, a contact's location (which enters nothing) is shown
        # as its next placement's.
        shown = placement.copy()
        following = 0
        for k in range(n, -1, -1):
            if on_ground[k]:
                following = placement[k]
            else:
                shown[k] = following
        slot_numbers = np.arange(1, slots + 1)[:, None]
        slot_of = (shown[None, :] == slot_numbers).astype(float)
        knots = np.bincount(placement[on_ground], minlength=slots + 1)[1: slots + 1]
        first = np.where(knots > 0, np.argmax(placement[None, :] == slot_numbers, axis=1), n)
        # Which location the knot formulation holds at each knot: the measured
        # one from knot 0, a placement's on its knots on the ground; each also
        # one knot past its last knot on the ground (p[k+1] = p[k] when Γ_k = 1).
        held = np.full(n + 1, -1)  # -1: free (swinging), 0: measured, s + 1: placement s
        held[0] = 0
        for k in range(1, n + 1):
            if on_ground[k - 1]:
                held[k] = held[k - 1]
            elif on_ground[k]:
                held[k] = placement[k]
        fixed = (held == 0).astype(float)
        hold = (held[None, :] == slot_numbers).astype(float)
        values.update({
            f"slot_of/{name}": slot_of,
            f"slot_nominal/{name}": schedule.nominal[first].T,
            f"slot_rotation/{name}": column_major_rotations(schedule.rotation[first]),
            f"slot_hold/{name}": hold,
            f"slot_used/{name}": (knots > 0).astype(float)[None, :],
            f"fixed/{name}": fixed[None, :],
        })
        return values

    def initial_guess(self, parameters):
        return {f"foothold/{c.name}": parameters[f"slot_nominal/{c.name}"] for c in self.contacts}
