"""The published transcription of the centroidal problem (``formulation: knots``).

States (CoM, velocity, angular momentum) and every contact's location are
decision variables at every knot, contact velocities at every interval; the
dynamics are equality constraints. A contact's location moves only while it
swings (``p_c[k+1] = p_c[k] + Δ (1 − Γ_ck) v_c[k]``).
"""

from __future__ import annotations

import casadi
import numpy as np

from layered_locomotion.centroidal.ocp import CentroidalOcp, ContactSchedule


class KnotOcp(CentroidalOcp):
    """Multiple-shooting transcription: states and contact locations per knot."""

    formulation = "knots"

    def _transcribe(self):
        b, n, dt = self.builder, self.horizon, self.knot_dt
        com = b.variable("com", 3, n + 1)
        vel = b.variable("vel", 3, n + 1)
        rotational = [b.variable(block, 3, n + 1) for block in self.model.blocks]
        self.velocities: dict[str, casadi.SX] = {}
        self.landed: dict[str, casadi.SX] = {}  # 1 where on the ground in a future placement
        for contact in self.contacts:
            name = contact.name
            self.positions[name] = b.variable(f"position/{name}", 3, n + 1)
            self.velocities[name] = b.variable(f"velocity/{name}", 3, n)
            self.landed[name] = b.parameter(f"landed/{name}", 1, n + 1)
        b.equal(com[:, 0], self.com0, family="dynamics")
        b.equal(vel[:, 0], self.vel0, family="dynamics")
        for state, initial in zip(rotational, self.model.initial):
            b.equal(state[:, 0], initial, family="dynamics")
        for contact in self.contacts:
            b.equal(self.positions[contact.name][:, 0], self.position0[contact.name], family="dynamics")
        for k in range(n):
            rate = self.momentum_rate(k, com[:, k], vel[:, k], {c: p[:, k] for c, p in self.positions.items()})
            b.equal(com[:, k + 1], com[:, k] + dt * rate.com_velocity, family="dynamics")
            b.equal(vel[:, k + 1], vel[:, k] + dt * rate.linear_momentum_rate, family="dynamics")
            now = [state[:, k] for state in rotational]
            for state, value, derivative in zip(rotational, now, self.model.rate(now, rate.angular_momentum_rate)):
                b.equal(state[:, k + 1], value + dt * derivative, family="dynamics")
            for contact in self.contacts:
                name = contact.name
                b.equal(
                    self.positions[name][:, k + 1],
                    self.positions[name][:, k] + dt * (1 - self.active[name][0, k]) * self.velocities[name][:, k],
                    family="dynamics",
                )
        return com, vel, rotational

    def _contact_box(self, lower: np.ndarray, upper: np.ndarray) -> None:
        # Only on future placements: a swinging foot may be far from its next
        # foothold, and a foot already on the ground cannot move (its measured
        # position may differ slightly from the plan, e.g. sunk into a soft
        # floor).
        for contact in self.contacts:
            name = contact.name
            for k in range(1, self.horizon + 1):
                error = casadi.mtimes(self.rotation_at(name, k).T, self.positions[name][:, k] - self.nominal[name][:, k])
                self.box_rows(name, error, self.landed[name][0, k], lower, upper)

    def _contact_cost(self, weight: float) -> None:
        for contact in self.contacts:
            name = contact.name
            self.builder.add_least_squares(self.positions[name] - self.nominal[name], weight)

    def contact_values(self, name: str, schedule: ContactSchedule) -> dict[str, np.ndarray]:
        values = super().contact_values(name, schedule)
        values[f"landed/{name}"] = schedule.landed[None, :]
        return values

    def initial_guess(self, parameters):
        guess = {
            "com": parameters["com_ref"],
            "vel": np.zeros((3, self.horizon + 1)),
            **self.model.guess(parameters),
        }
        for contact in self.contacts:
            guess[f"position/{contact.name}"] = parameters[f"nominal/{contact.name}"]
        return guess
