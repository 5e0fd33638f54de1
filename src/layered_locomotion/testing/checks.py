"""Checks of MPC solutions that plugin tests can reuse."""

from __future__ import annotations

import numpy as np

from layered_locomotion.centroidal.friction import linearized_cone
from layered_locomotion.messages import ContactPlan, MpcSolution


def max_cone_violation(solution: MpcSolution, plan: ContactPlan, *, time: float, mu: float) -> float:
    """Largest violation [N] of the linearised friction cone by any corner force
    of ``solution`` at any knot (<= 0: all forces inside their cones)."""
    cone = linearized_cone(mu)
    worst = -np.inf
    for name, forces in solution.corner_forces.items():
        for knot in range(forces.shape[0]):
            phase = plan.current_or_next_phase(name, time + knot * solution.knot_dt)
            local = forces[knot] @ phase.rotation  # rows: Rᵀ f
            worst = max(worst, float(np.max(local @ cone.T)))
    return worst


def max_contact_box_violation(
    solution: MpcSolution, plan: ContactPlan, *, time: float, lower: np.ndarray, upper: np.ndarray
) -> float:
    """Largest violation [m] of the contact-location box at knots where the
    contact is on the ground (<= 0: inside)."""
    worst = -np.inf
    for name, positions in solution.contact_positions.items():
        for knot in range(1, positions.shape[0]):
            t = time + knot * solution.knot_dt
            if not plan.is_active(name, t):
                continue
            phase = plan.current_or_next_phase(name, t)
            error = phase.rotation.T @ (positions[knot] - phase.position)
            worst = max(worst, float(np.max(np.concatenate([lower - error, error - upper]))))
    return worst
