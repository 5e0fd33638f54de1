"""Least-squares tasks of the whole-body QP.

A task is ``w ‖A x_c − b‖²`` over a block ``x_c = x[columns]`` of the QP
variables ``x = [v̇, f_1, ..., f_k]`` (joint accelerations in Pinocchio's
convention, then the world-frame force at each stance corner). Subclasses give
``A``, ``b`` and the block; the base class adds the task to the QP cost
``½ xᵀ H x + gᵀ x`` (only the block's part of ``H`` is touched: cheaper).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from layered_locomotion.wbc.qp_model import RobotTerms


@dataclass(frozen=True)
class VariableLayout:
    """Where each block lives in ``x``.

    Attributes:
        nv: number of accelerations.
        stance: stance contact names, in variable order.
        corner_counts: corners per stance contact.
    """

    nv: int
    stance: tuple[str, ...]
    corner_counts: tuple[int, ...]

    @property
    def size(self) -> int:
        return self.nv + 3 * sum(self.corner_counts)

    def force_slice(self, name: str) -> slice:
        """Columns of contact ``name``'s corner forces, ``3 * n_corners`` wide."""
        start = self.nv
        for contact, count in zip(self.stance, self.corner_counts):
            if contact == name:
                return slice(start, start + 3 * count)
            start += 3 * count
        raise KeyError(name)


class Task(ABC):
    """A weighted least-squares objective ``weight ‖A x − b‖²``."""

    def __init__(self, *, weight: float) -> None:
        self.weight = float(weight)

    @abstractmethod
    def residual(self, terms: RobotTerms, layout: VariableLayout) -> tuple[np.ndarray, np.ndarray, slice]:
        """``(A, b, columns)`` at the current state; ``A`` acts on ``x[columns]``."""

    def add_to(self, hessian: np.ndarray, gradient: np.ndarray, terms: RobotTerms, layout: VariableLayout) -> None:
        if self.weight == 0.0:
            return
        a, b, columns = self.residual(terms, layout)
        hessian[columns, columns] += self.weight * (a.T @ a)
        gradient[columns] -= self.weight * (a.T @ b)


class ContactForceTask(Task):
    """Stance corner forces towards targets [N] (the MPC's), weighted separately
    along the contact normal and the tangents, plus a pull of the tangential
    components towards zero.

    Why split: with several contacts, tangential forces that cancel each other
    (internal forces) change neither the momentum nor the MPC's cost when it
    lacks a tangential regulariser; tracking them makes feet creep on MuJoCo's
    soft contacts. With ``tangential_weight = 0`` the net tangential force comes
    from the momentum task (whose feed-forward is the MPC's total force) and
    the regulariser picks the distribution with the least internal force.

    Set before each solve: ``targets`` (contact -> (n_corners, 3)) and
    ``rotations`` (contact -> (3, 3) contact frame, z the normal).
    """

    def __init__(self, *, normal_weight: float, tangential_weight: float, tangential_regularization: float) -> None:
        super().__init__(weight=1.0)
        self.normal = np.sqrt(normal_weight)
        self.tangential = np.sqrt(tangential_weight)
        self.regularization = np.sqrt(tangential_regularization)
        self.targets: dict[str, np.ndarray] = {}
        self.rotations: dict[str, np.ndarray] = {}

    def residual(self, terms, layout):
        n_forces = layout.size - layout.nv
        a = np.zeros((2 * n_forces, n_forces))
        b = np.zeros(2 * n_forces)
        row = 0
        for name in layout.stance:
            start = layout.force_slice(name).start - layout.nv
            rotation = self.rotations[name]
            tracking = rotation.T * np.array([self.tangential, self.tangential, self.normal])[:, None]
            pull = rotation.T[:2] * self.regularization
            for j, target in enumerate(np.asarray(self.targets[name], float)):
                cols = slice(start + 3 * j, start + 3 * j + 3)
                a[row : row + 3, cols] = tracking
                b[row : row + 3] = tracking @ target
                a[row + 3 : row + 5, cols] = pull
                row += 6
        return a[:row], b[:row], slice(layout.nv, layout.size)


class MomentumTask(Task):
    """Centroidal momentum rate ``A_g v̇ + Ȧ_g v`` towards a desired rate.

    ``desired`` (6,) is set before each solve [N, N m]; ``axes_weights`` (6,)
    weighs the linear and angular rows.
    """

    def __init__(self, *, weight: float, axes_weights: np.ndarray) -> None:
        super().__init__(weight=weight)
        self.axes = np.sqrt(np.asarray(axes_weights, dtype=float))
        self.desired = np.zeros(6)

    def residual(self, terms, layout):
        b = self.desired - terms.centroidal_drift
        return self.axes[:, None] * terms.centroidal_map, self.axes * b, slice(0, layout.nv)


class BaseOrientationTask(Task):
    """Base angular acceleration (world) towards ``Kp log(R_ref Rᵀ) − Kd ω``."""

    def __init__(self, *, weight: float, kp: float, kd: float) -> None:
        super().__init__(weight=weight)
        self.kp, self.kd = kp, kd
        self.reference = np.eye(3)

    def residual(self, terms, layout):

        error = pin.log3(self.reference @ terms.base_rotation.T)
        desired = self.kp * error - self.kd * terms.base_angular_velocity
        return terms.base_angular_jacobian, desired - terms.base_angular_drift, slice(0, layout.nv)


class SwingFootTask(Task):
    """Linear acceleration of the swinging contacts towards their trajectories.

    ``targets`` maps a contact name to ``(position [m], velocity [m/s],
    acceleration [m/s²])``; contacts in stance are skipped by the controller.
    """

    def __init__(self, *, weight: float, kp: float, kd: float) -> None:
        super().__init__(weight=weight)
        self.kp, self.kd = kp, kd
        self.targets: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def residual(self, terms, layout):
        rows_a, rows_b = [], []
        for name, (position, velocity, acceleration) in self.targets.items():
            contact = terms.contacts[name]
            desired = (
                np.asarray(acceleration)
                + self.kp * (np.asarray(position) - contact.position)
                + self.kd * (np.asarray(velocity) - contact.velocity[:3])
            )
            rows_a.append(contact.jacobian[:3])
            rows_b.append(desired - contact.drift[:3])
        if not rows_a:
            return np.zeros((0, layout.nv)), np.zeros(0), slice(0, layout.nv)
        return np.vstack(rows_a), np.concatenate(rows_b), slice(0, layout.nv)


class PostureTask(Task):
    """Joint accelerations towards ``Kp (q_nom − q) − Kd q̇`` [rad/s²]."""

    def __init__(self, *, weight: float, kp: float, kd: float, nominal: np.ndarray) -> None:
        super().__init__(weight=weight)
        self.kp, self.kd = kp, kd
        self.nominal = np.asarray(nominal, dtype=float)  # Pinocchio joint coordinates

    def residual(self, terms, layout):
        desired = self.kp * (self.nominal - terms.q[7:]) - self.kd * terms.v[6:]
        return np.eye(layout.nv - 6), desired, slice(6, layout.nv)

    def add_to(self, hessian, gradient, terms, layout):
        # A is the identity on the joint block: add to the diagonal directly.
        _, desired, columns = self.residual(terms, layout)
        index = np.arange(columns.start, columns.stop)
        hessian[index, index] += self.weight
        gradient[columns] -= self.weight * desired


class RegularizationTask(Task):
    """``‖x‖²``: keeps the Hessian positive definite."""

    def residual(self, terms, layout):
        return np.eye(layout.size), np.zeros(layout.size), slice(0, layout.size)

    def add_to(self, hessian, gradient, terms, layout):
        hessian[np.diag_indices(layout.size)] += self.weight
