"""Centroidal dynamics, written once for NumPy and CasADi.

State: CoM ``p`` [m], linear momentum ``h_lin`` [kg m/s], angular momentum
about the CoM ``h_ang`` [kg m^2/s]. Inputs: corner forces ``f_i`` [N] at
corner positions ``p_i`` [m] with contact status ``Γ_i`` in {0, 1}, and an
optional constant force ``θ`` [N] on the CoM::

    ṗ     = h_lin / m
    ḣ_lin = Σ Γ_i f_i + m g + θ
    ḣ_ang = Σ Γ_i (p_i − p) × f_i

The same function evaluates numerically (NumPy arrays of shape (3,)) or
symbolically (CasADi column vectors), selected by the ``ops`` argument.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Sequence

import numpy as np

from layered_locomotion.messages import GRAVITY


class ArrayOps(NamedTuple):
    """The few operations the dynamics need from an array library."""

    cross: Callable[[Any, Any], Any]
    dot: Callable[[Any, Any], Any]
    vector: Callable[[Sequence[float]], Any]


NUMPY_OPS = ArrayOps(
    cross=np.cross, dot=np.dot, vector=lambda values: np.asarray(values, dtype=float)
)


def casadi_ops() -> ArrayOps:
    """Operations on CasADi column vectors (imports CasADi)."""
    import casadi

    return ArrayOps(
        cross=casadi.cross, dot=casadi.dot, vector=lambda values: casadi.DM(list(values))
    )


class MomentumRate(NamedTuple):
    """Time derivative of the centroidal state."""

    com_velocity: Any  # ṗ [m/s]
    linear_momentum_rate: Any  # ḣ_lin [N]
    angular_momentum_rate: Any  # ḣ_ang [N m]


def centroidal_derivative(
    com: Any,
    linear_momentum: Any,
    corner_positions: Sequence[Any],
    corner_forces: Sequence[Any],
    corner_status: Sequence[Any],
    *,
    mass: float,
    external_force: Any = None,
    ops: ArrayOps = NUMPY_OPS,
) -> MomentumRate:
    """Centroidal dynamics at one instant.

    Args:
        com: CoM position [m].
        linear_momentum: linear momentum [kg m/s] (per unit mass: velocity, with ``mass=1``).
        corner_positions: world position of each corner [m].
        corner_forces: force at each corner [N].
        corner_status: 1 if the corner's contact is active, else 0 (number or symbol).
        mass: total mass [kg].
        external_force: constant force on the CoM [N] (``None``: no force).
        ops: array operations (:data:`NUMPY_OPS` or :func:`casadi_ops`).
    """
    if not (len(corner_positions) == len(corner_forces) == len(corner_status)):
        raise ValueError("corner_positions, corner_forces and corner_status differ in length")
    force_sum = mass * ops.vector(GRAVITY)
    torque_sum = ops.vector((0.0, 0.0, 0.0))
    for position, force, status in zip(corner_positions, corner_forces, corner_status):
        force_sum = force_sum + status * force
        torque_sum = torque_sum + status * ops.cross(position - com, force)
    if external_force is not None:
        force_sum = force_sum + external_force
    return MomentumRate(linear_momentum / mass, force_sum, torque_sum)
