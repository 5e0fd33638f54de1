"""Least-squares tasks of the whole-body QP.

A task is ``w ‖A x_c − b‖²`` over a block ``x_c = x[columns]`` of the QP
variables ``x = [v̇, f_1, ..., f_k]`` (joint accelerations in Pinocchio's
convention, then the world-frame force at each stance corner). Subclasses give
``A``, ``b`` and the block (:meth:`Task.residual`, the definition);
:meth:`Task.add_to` adds the task to the QP cost ``½ xᵀ H x + gᵀ x`` as
``H += w AᵀA``, ``g −= w Aᵀb``.

The controller assembles the cost faster than one ``add_to`` per task
(numpy's per-call overhead dominates at these sizes), with the same result:

* :class:`AccelerationTask` (momentum, base orientation, swing feet): ``A``
  changes with the state; their rows, scaled by ``√w``, are stacked and
  multiplied once (:func:`stacked_acceleration_rows`);
* :class:`FixedHessianTask` (contact forces, posture, regularisation): ``AᵀA``
  depends only on the stance set and the contact frames, so the controller
  keeps it per stance set and each tick only adds the gradient.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property, lru_cache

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

    @cached_property
    def _force_slices(self) -> dict[str, slice]:
        slices, start = {}, self.nv
        for contact, count in zip(self.stance, self.corner_counts):
            slices[contact] = slice(start, start + 3 * count)
            start += 3 * count
        return slices

    def force_slice(self, name: str) -> slice:
        """Columns of contact ``name``'s corner forces, ``3 * n_corners`` wide."""
        return self._force_slices[name]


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


class AccelerationTask(Task):
    """A task on ``v̇`` (``columns = [0, nv)``) whose ``A`` changes with the state."""


class FixedHessianTask(Task):
    """A task whose ``AᵀA`` is fixed for a stance set and contact frames.

    :meth:`add_hessian` + :meth:`add_gradient` equal :meth:`Task.add_to`.
    """

    @abstractmethod
    def add_hessian(self, hessian: np.ndarray, layout: VariableLayout) -> None:
        """``hessian += w AᵀA`` on the task's block."""

    @abstractmethod
    def add_gradient(self, gradient: np.ndarray, terms: RobotTerms, layout: VariableLayout) -> None:
        """``gradient −= w Aᵀb`` on the task's block."""

    def add_to(self, hessian, gradient, terms, layout):
        if self.weight == 0.0:
            return
        self.add_hessian(hessian, layout)
        self.add_gradient(gradient, terms, layout)


def stacked_acceleration_rows(
    tasks: list[AccelerationTask], terms: RobotTerms, layout: VariableLayout
) -> tuple[np.ndarray, np.ndarray]:
    """``(S, s)``: the rows ``√w A`` and ``√w b`` of all tasks, stacked, so that
    ``Σ w AᵀA = SᵀS`` and ``Σ w Aᵀb = Sᵀs`` are one product each."""
    blocks, targets, weights = [], [], []
    for task in tasks:
        if task.weight == 0.0:
            continue
        a, b, _ = task.residual(terms, layout)
        if b.size == 0:
            continue
        blocks.append(a)
        targets.append(b)
        weights.append(task.weight)
    if not blocks:
        return np.zeros((0, layout.nv)), np.zeros(0)
    scale = _row_scale(tuple(weights), tuple(b.size for b in targets))
    return np.concatenate(blocks) * scale[:, None], np.concatenate(targets) * scale


@lru_cache(maxsize=64)
def _row_scale(weights: tuple[float, ...], sizes: tuple[int, ...]) -> np.ndarray:
    """``√w`` of each stacked row (few distinct sets: one per number of swinging feet)."""
    scale = np.repeat(np.sqrt(weights), sizes)
    scale.setflags(write=False)
    return scale


class ContactForceTask(FixedHessianTask):
    """Stance corner forces towards targets [N] (the MPC's), weighted separately
    along the contact normal and the tangents, plus a pull of the tangential
    components towards zero.

    Why split: with several contacts, tangential forces that cancel each other
    (internal forces) change neither the momentum nor the MPC's cost when it
    lacks a tangential regulariser; tracking them makes feet creep on MuJoCo's
    soft contacts. With ``tangential_weight = 0`` the net tangential force comes
    from the momentum task (whose feed-forward is the MPC's total force) and
    the regulariser picks the distribution with the least internal force.

    Set before each solve, one row per stance corner in variable order:
    ``targets`` (n_corners, 3) and ``rotations`` (n_corners, 3, 3) (the
    corner's contact frame, z the normal).

    Per corner (rotation ``R``, target ``t``) the cost is
    ``‖D_t Rᵀ (f − t)‖² + ‖D_r Rᵀ f‖²`` with ``D_t = diag(√w_t, √w_t, √w_n)``
    and ``D_r = diag(√w_r, √w_r, 0)``: Hessian block ``R (D_t² + D_r²) Rᵀ``,
    gradient ``−R D_t² Rᵀ t``.
    """

    def __init__(self, *, normal_weight: float, tangential_weight: float, tangential_regularization: float) -> None:
        super().__init__(weight=1.0)
        self.normal = np.sqrt(normal_weight)
        self.tangential = np.sqrt(tangential_weight)
        self.regularization = np.sqrt(tangential_regularization)
        self.tracking_weights = np.array([self.tangential, self.tangential, self.normal]) ** 2
        self.pull_weights = np.array([self.regularization, self.regularization, 0.0]) ** 2
        self.targets = np.zeros((0, 3))
        self.rotations = np.zeros((0, 3, 3))
        self._map_rotations: np.ndarray | None = None
        self._map = np.zeros((0, 0))

    def residual(self, terms, layout):
        corners = self.rotations.shape[0]
        a = np.zeros((6 * corners, 3 * corners))
        b = np.zeros(6 * corners)
        for j, (rotation, target) in enumerate(zip(self.rotations, self.targets)):
            tracking = rotation.T * np.sqrt(self.tracking_weights)[:, None]
            a[6 * j : 6 * j + 3, 3 * j : 3 * j + 3] = tracking
            b[6 * j : 6 * j + 3] = tracking @ target
            a[6 * j + 3 : 6 * j + 5, 3 * j : 3 * j + 3] = rotation.T[:2] * self.regularization
        return a, b, slice(layout.nv, layout.size)

    def add_hessian(self, hessian, layout):
        weights = self.tracking_weights + self.pull_weights
        for j, rotation in enumerate(self.rotations):
            block = slice(layout.nv + 3 * j, layout.nv + 3 * j + 3)
            hessian[block, block] += self.weight * (rotation * weights) @ rotation.T

    def add_gradient(self, gradient, terms, layout):
        gradient[layout.nv :] -= self.weight * (self._tracking_map() @ self.targets.ravel())

    def _tracking_map(self) -> np.ndarray:
        """Block-diagonal ``R D_t² Rᵀ`` over the corners. Cached until ``rotations``
        is replaced by another array (the controller replaces it only when the
        planned contact frames change)."""
        if self._map_rotations is not self.rotations:
            corners = self.rotations.shape[0]
            self._map = np.zeros((3 * corners, 3 * corners))
            for j, rotation in enumerate(self.rotations):
                self._map[3 * j : 3 * j + 3, 3 * j : 3 * j + 3] = (rotation * self.tracking_weights) @ rotation.T
            self._map_rotations = self.rotations
        return self._map


class MomentumTask(AccelerationTask):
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


class BaseOrientationTask(AccelerationTask):
    """Base angular acceleration (world) towards ``Kp log(R_ref Rᵀ) + Kd (ω_ref − ω)``.

    ``reference`` (3, 3) and ``angular_velocity`` ω_ref (3,) [rad/s], world
    axes, are set by the controller (upright at the plan's heading and yaw
    rate, or the initial heading when the plan has none).
    """

    def __init__(self, *, weight: float, kp: float, kd: float) -> None:
        super().__init__(weight=weight)
        self.kp, self.kd = kp, kd
        self.reference = np.eye(3)
        self.angular_velocity = np.zeros(3)

    def residual(self, terms, layout):
        error = pin.log3(self.reference @ terms.base_rotation.T)
        desired = self.kp * error + self.kd * (self.angular_velocity - terms.base_angular_velocity)
        return terms.base_angular_jacobian, desired - terms.base_angular_drift, slice(0, layout.nv)


class SwingFootTask(AccelerationTask):
    """Linear acceleration of the swinging contacts towards their trajectories.

    ``targets`` maps a contact name to ``(position [m], velocity [m/s],
    acceleration [m/s²])``; contacts in stance are skipped by the controller.
    """

    def __init__(self, *, weight: float, kp: float, kd: float) -> None:
        super().__init__(weight=weight)
        self.kp, self.kd = kp, kd
        self.targets: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def residual(self, terms, layout):
        if not self.targets:  # all feet in stance: the common case, kept cheap
            return np.zeros((0, layout.nv)), np.zeros(0), slice(0, layout.nv)
        rows_a, rows_b = [], []
        for name, (position, velocity, acceleration) in self.targets.items():
            contact = terms.contact(name)
            desired = (
                np.asarray(acceleration)
                + self.kp * (np.asarray(position) - contact.position)
                + self.kd * (np.asarray(velocity) - contact.velocity[:3])
            )
            rows_a.append(contact.jacobian[:3])
            rows_b.append(desired - contact.drift[:3])
        return np.vstack(rows_a), np.concatenate(rows_b), slice(0, layout.nv)


class PostureTask(FixedHessianTask):
    """Joint accelerations towards ``Kp (q_nom − q) − Kd q̇`` [rad/s²]."""

    def __init__(self, *, weight: float, kp: float, kd: float, nominal: np.ndarray) -> None:
        super().__init__(weight=weight)
        self.kp, self.kd = kp, kd
        self.nominal = np.asarray(nominal, dtype=float)  # Pinocchio joint coordinates

    def residual(self, terms, layout):
        return np.eye(layout.nv - 6), self._desired(terms), slice(6, layout.nv)

    def _desired(self, terms) -> np.ndarray:
        return self.kp * (self.nominal - terms.q[7:]) - self.kd * terms.v[6:]

    def add_hessian(self, hessian, layout):
        # A is the identity on the joint block: add to the diagonal directly.
        index = np.arange(6, layout.nv)
        hessian[index, index] += self.weight

    def add_gradient(self, gradient, terms, layout):
        gradient[6 : layout.nv] -= self.weight * self._desired(terms)


class RegularizationTask(FixedHessianTask):
    """``‖x‖²``: keeps the Hessian positive definite."""

    def residual(self, terms, layout):
        return np.eye(layout.size), np.zeros(layout.size), slice(0, layout.size)

    def add_hessian(self, hessian, layout):
        hessian[np.diag_indices(layout.size)] += self.weight

    def add_gradient(self, gradient, terms, layout):
        pass  # b = 0
