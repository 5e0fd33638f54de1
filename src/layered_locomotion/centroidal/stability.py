"""The adaptive feedback and stability conditions of the stable centroidal MPC
(paper §III), per unit mass, written once for NumPy and CasADi.

Coordinates, with reference ``p_n, ṗ_n, p̈_n`` and diagonal gains ``k1, k2``::

    z1 = p − p_n
    z2 = k1 z1 + v − ṗ_n                     (v = h_lin / m)
    u_n = −(k1 + k2) z2 + k1² z1 − g − θ̂ + p̈_n
    θ̂̇ = γ z2

With ``u = u_n + ν`` the aggregate contact force per unit mass and ``θ`` a
constant force per unit mass, ``ż1 = −k1 z1 + z2`` and ``ż2 = −k2 z2 + θ − θ̂ + ν``,
so ``V = |z1|² + |z2|² + |θ − θ̂|² + |η|²`` has, for the (z, θ̂) part,
``V̇/2 = −z1ᵀk1z1 − z2ᵀk2z2 + z1ᵀz2 + z2ᵀν`` (the first stability constraint).
"""

from __future__ import annotations

from typing import Any, NamedTuple

from layered_locomotion.centroidal.dynamics import NUMPY_OPS, ArrayOps
from layered_locomotion.messages import GRAVITY


class TrackingErrors(NamedTuple):
    z1: Any  # CoM position error [m]
    z2: Any  # k1 z1 + velocity error [m/s]


def tracking_errors(com: Any, velocity: Any, com_ref: Any, velocity_ref: Any, k1: Any) -> TrackingErrors:
    """``z1`` and ``z2`` (element-wise gains)."""
    z1 = com - com_ref
    return TrackingErrors(z1, k1 * z1 + velocity - velocity_ref)


def adaptive_feedback(
    errors: TrackingErrors, acceleration_ref: Any, theta_hat: Any, k1: Any, k2: Any, *, ops: ArrayOps = NUMPY_OPS
) -> Any:
    """``u_n`` [m/s^2]: the aggregate contact force per unit mass of eq. (5)."""
    return -(k1 + k2) * errors.z2 + k1 * k1 * errors.z1 - ops.vector(GRAVITY) - theta_hat + acceleration_ref


def lyapunov_rate(errors: TrackingErrors, nu: Any, k1: Any, k2: Any, *, ops: ArrayOps = NUMPY_OPS) -> Any:
    """``−z1ᵀk1z1 − z2ᵀk2z2 + z1ᵀz2 + z2ᵀν``; the first constraint asks it ≤ 0."""
    z1, z2 = errors
    return -ops.dot(z1, k1 * z1) - ops.dot(z2, k2 * z2) + ops.dot(z1, z2) + ops.dot(z2, nu)


def adaptation_update(theta_hat: Any, z2: Any, *, elapsed_s: float, gain: float = 1.0) -> Any:
    """One explicit step of ``θ̂̇ = γ z2`` over ``elapsed_s`` [s] (per unit mass)."""
    return theta_hat + gain * elapsed_s * z2
