"""Least-squares tasks of the whole-body QP.

A task is ``w ‖A x_c − b‖²`` over a block ``x_c = x[columns]`` of the QP
variables ``x = [v̇, f_1, ..., f_k]`` (joint accelerations in Pinocchio's
convention, then the world-frame force at each stance corner). Each task
gives its :class:`Objective` (``name``, ``weight``, ``A``, ``b``, ``columns``)
at the current state (:meth:`Task.objective`, the definition);
:meth:`Task.add_to` adds it to the QP cost ``½ xᵀ H x + gᵀ x`` as
``H += w AᵀA``, ``g −= w Aᵀb``.

Targets: each task has a typed ``set_target(...)``; the controller gathers
what the plan and the MPC ask for this tick in one :class:`TaskReferences`
and hands it to every task's :meth:`Task.follow`, which picks its part and
calls ``set_target``.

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
from types import MappingProxyType
from typing import ClassVar, Mapping, NamedTuple

import numpy as np
import pinocchio as pin

from layered_locomotion.messages import GRAVITY, SwingSample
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


class Objective(NamedTuple):
    """``weight ‖a x[columns] − b‖²``, one task's term of the QP cost.

    Attributes:
        name: the task's name (its key under ``wbc.tasks``).
        weight: ``w`` (≥ 0).
        a: (rows, width of ``columns``). b: (rows,).
        columns: the block of ``x`` that ``a`` acts on.
    """

    name: str
    weight: float
    a: np.ndarray
    b: np.ndarray
    columns: slice


class TaskReferences(NamedTuple):
    """What the plan and the MPC ask of the tasks at one WBC tick (world frame).

    Attributes:
        time: [s].
        layout: the QP's variable layout (the stance set).
        corner_rotations: planned contact frame of each stance corner, (n_corners, 3, 3).
        corner_forces: the MPC's force at each stance corner [N], (n_corners, 3).
        total_force: the MPC's total contact force [N], (3,).
        com_position [m], com_velocity [m/s], angular_momentum [kg m²/s]: the
            MPC's prediction at ``time``, (3,) each.
        base_orientation: base orientation target, (3, 3); base_angular_velocity:
            its angular velocity [rad/s], (3,).
        swing: swinging contact name -> its planned sample at ``time``.
        swing_orientations: swinging flat contact (several corners) name ->
            its sole's target orientation (3, 3), world (held at rest).
    """

    time: float
    layout: VariableLayout
    corner_rotations: np.ndarray
    corner_forces: np.ndarray
    total_force: np.ndarray
    com_position: np.ndarray
    com_velocity: np.ndarray
    angular_momentum: np.ndarray
    base_orientation: np.ndarray
    base_angular_velocity: np.ndarray
    swing: Mapping[str, SwingSample]
    swing_orientations: Mapping[str, np.ndarray] = MappingProxyType({})


class Task(ABC):
    """A weighted least-squares objective ``weight ‖A x − b‖²``.

    Subclasses set :attr:`name`, give :meth:`objective`, a keyword-only
    ``set_target(...)`` and :meth:`follow`. ``kp`` [1/s²] and ``kd`` [1/s]
    are the gains of :meth:`pd_acceleration` (0 for tasks without feedback).
    """

    name: ClassVar[str]

    def __init__(self, *, weight: float, kp: float = 0.0, kd: float = 0.0) -> None:
        self.weight = float(weight)
        self.kp, self.kd = float(kp), float(kd)

    @abstractmethod
    def objective(self, terms: RobotTerms, layout: VariableLayout) -> Objective:
        """The objective at the current state and target."""

    def follow(self, references: TaskReferences) -> None:
        """Take this task's target from ``references`` (default: the target is fixed)."""

    def pd_acceleration(
        self, error: np.ndarray, velocity_error: np.ndarray, *, feedforward: np.ndarray | float = 0.0
    ) -> np.ndarray:
        """``feedforward + kp error + kd velocity_error``: the reference
        acceleration of a PD on ``error`` [m or rad] and ``velocity_error``
        [m/s or rad/s], with the feed-forward acceleration [m/s² or rad/s²]."""
        return feedforward + self.kp * error + self.kd * velocity_error

    def add_to(self, hessian: np.ndarray, gradient: np.ndarray, terms: RobotTerms, layout: VariableLayout) -> None:
        """``hessian += w AᵀA``, ``gradient −= w Aᵀb`` on the task's block."""
        if self.weight == 0.0:
            return
        objective = self.objective(terms, layout)
        columns = objective.columns
        hessian[columns, columns] += objective.weight * (objective.a.T @ objective.a)
        gradient[columns] -= objective.weight * (objective.a.T @ objective.b)

    def _objective(self, a: np.ndarray, b: np.ndarray, columns: slice) -> Objective:
        return Objective(self.name, self.weight, a, b, columns)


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


def stacked_acceleration_rows(
    tasks: list[AccelerationTask], terms: RobotTerms, layout: VariableLayout
) -> tuple[np.ndarray, np.ndarray]:
    """``(S, s)``: the rows ``√w A`` and ``√w b`` of all tasks, stacked, so that
    ``Σ w AᵀA = SᵀS`` and ``Σ w Aᵀb = Sᵀs`` are one product each."""
    blocks, targets, weights = [], [], []
    for task in tasks:
        if task.weight == 0.0:
            continue
        objective = task.objective(terms, layout)
        if objective.b.size == 0:
            continue
        blocks.append(objective.a)
        targets.append(objective.b)
        weights.append(objective.weight)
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

    Per corner (rotation ``R``, target ``t``) the cost is
    ``‖D_t Rᵀ (f − t)‖² + ‖D_r Rᵀ f‖²`` with ``D_t = diag(√w_t, √w_t, √w_n)``
    and ``D_r = diag(√w_r, √w_r, 0)``: Hessian block ``R (D_t² + D_r²) Rᵀ``,
    gradient ``−R D_t² Rᵀ t``. The weights are inside ``A``: ``weight`` is 1.
    """

    name = "contact_force"

    def __init__(self, *, normal_weight: float, tangential_weight: float, tangential_regularization: float) -> None:
        super().__init__(weight=1.0)
        self.normal = np.sqrt(normal_weight)
        self.tangential = np.sqrt(tangential_weight)
        self.regularization = np.sqrt(tangential_regularization)
        self.tracking_weights = np.array([self.tangential, self.tangential, self.normal]) ** 2
        self.pull_weights = np.array([self.regularization, self.regularization, 0.0]) ** 2
        self._forces = np.zeros((0, 3))
        self._rotations = np.zeros((0, 3, 3))
        self._map_rotations: np.ndarray | None = None
        self._map = np.zeros((0, 0))

    @property
    def forces(self) -> np.ndarray:
        """Target force of each stance corner [N], (n_corners, 3)."""
        return self._forces

    @property
    def rotations(self) -> np.ndarray:
        """Contact frame of each stance corner (z the normal), (n_corners, 3, 3)."""
        return self._rotations

    def set_target(self, *, forces: np.ndarray, rotations: np.ndarray) -> None:
        """One row per stance corner in variable order: ``forces`` [N] (n, 3)
        and the corner's contact frame ``rotations`` (n, 3, 3). Pass the same
        ``rotations`` array while the frames do not change: a map built from
        it is kept until another array comes."""
        self._forces, self._rotations = forces, rotations

    def follow(self, references: TaskReferences) -> None:
        self.set_target(forces=references.corner_forces, rotations=references.corner_rotations)

    def objective(self, terms, layout):
        corners = self._rotations.shape[0]
        a = np.zeros((6 * corners, 3 * corners))
        b = np.zeros(6 * corners)
        for j, (rotation, target) in enumerate(zip(self._rotations, self._forces)):
            tracking = rotation.T * np.sqrt(self.tracking_weights)[:, None]
            a[6 * j : 6 * j + 3, 3 * j : 3 * j + 3] = tracking
            b[6 * j : 6 * j + 3] = tracking @ target
            a[6 * j + 3 : 6 * j + 5, 3 * j : 3 * j + 3] = rotation.T[:2] * self.regularization
        return self._objective(a, b, slice(layout.nv, layout.size))

    def add_hessian(self, hessian, layout):
        weights = self.tracking_weights + self.pull_weights
        for j, rotation in enumerate(self._rotations):
            block = slice(layout.nv + 3 * j, layout.nv + 3 * j + 3)
            hessian[block, block] += self.weight * (rotation * weights) @ rotation.T

    def add_gradient(self, gradient, terms, layout):
        gradient[layout.nv :] -= self.weight * (self._tracking_map() @ self._forces.ravel())

    def _tracking_map(self) -> np.ndarray:
        """Block-diagonal ``R D_t² Rᵀ`` over the corners, cached until the
        target's ``rotations`` is another array."""
        if self._map_rotations is not self._rotations:
            corners = self._rotations.shape[0]
            self._map = np.zeros((3 * corners, 3 * corners))
            for j, rotation in enumerate(self._rotations):
                self._map[3 * j : 3 * j + 3, 3 * j : 3 * j + 3] = (rotation * self.tracking_weights) @ rotation.T
            self._map_rotations = self._rotations
        return self._map


class MomentumTask(AccelerationTask):
    """Centroidal momentum rate ``A_g v̇ + Ȧ_g v`` towards

        ḣ* = [m (a_ff + Kp (c* − c) + Kd (ċ* − ċ)),  Kd_L (L* − L)],

    ``a_ff = Σf* / m + g``, with the target CoM ``c*`` [m], velocity ``ċ*``
    [m/s], angular momentum ``L*`` [kg m²/s] and total contact force ``Σf*``
    [N] (the MPC's). The linear and angular rows are weighted by
    ``linear_weight`` and ``angular_weight`` (inside ``A``: ``weight`` is 1).

    Args:
        mass: robot mass [kg]. kp [1/s²], kd [1/s]: CoM gains. angular_kd: [1/s].
    """

    name = "momentum"

    def __init__(
        self, *, mass: float, linear_weight: float, angular_weight: float, kp: float, kd: float, angular_kd: float
    ) -> None:
        super().__init__(weight=1.0, kp=kp, kd=kd)
        self.mass = float(mass)
        self.angular_kd = float(angular_kd)
        self.axes = np.sqrt(np.array([linear_weight] * 3 + [angular_weight] * 3, dtype=float))
        self._com = np.zeros(3)
        self._velocity = np.zeros(3)
        self._angular_momentum = np.zeros(3)
        self._total_force = np.array([0.0, 0.0, -self.mass * GRAVITY[2]])

    def set_target(
        self, *, com_position: np.ndarray, com_velocity: np.ndarray, angular_momentum: np.ndarray, total_force: np.ndarray
    ) -> None:
        """Targets in the world frame: CoM [m], its velocity [m/s], angular
        momentum about it [kg m²/s], total contact force [N]; (3,) each."""
        self._com, self._velocity = com_position, com_velocity
        self._angular_momentum, self._total_force = angular_momentum, total_force

    def follow(self, references: TaskReferences) -> None:
        self.set_target(
            com_position=references.com_position,
            com_velocity=references.com_velocity,
            angular_momentum=references.angular_momentum,
            total_force=references.total_force,
        )

    def desired_rate(self, terms: RobotTerms) -> np.ndarray:
        """``ḣ*`` [N, N m], (6,)."""
        feedforward = self._total_force / self.mass + GRAVITY
        com_velocity = terms.momentum[:3] / self.mass
        linear = self.mass * self.pd_acceleration(
            self._com - terms.com, self._velocity - com_velocity, feedforward=feedforward
        )
        angular = self.angular_kd * (self._angular_momentum - terms.momentum[3:])
        return np.concatenate([linear, angular])

    def objective(self, terms, layout):
        b = self.desired_rate(terms) - terms.centroidal_drift
        return self._objective(self.axes[:, None] * terms.centroidal_map, self.axes * b, slice(0, layout.nv))


class BaseOrientationTask(AccelerationTask):
    """Base angular acceleration (world) towards ``Kp log(R* Rᵀ) + Kd (ω* − ω)``,
    with the target orientation ``R*`` and angular velocity ``ω*`` [rad/s]
    (world axes): upright at the plan's heading, yaw rate and pitch."""

    name = "base_orientation"

    def __init__(self, *, weight: float, kp: float, kd: float) -> None:
        super().__init__(weight=weight, kp=kp, kd=kd)
        self._orientation = np.eye(3)
        self._angular_velocity = np.zeros(3)

    @property
    def orientation(self) -> np.ndarray:
        """Target orientation ``R*``, (3, 3)."""
        return self._orientation

    @property
    def angular_velocity(self) -> np.ndarray:
        """Target angular velocity ``ω*`` [rad/s], (3,)."""
        return self._angular_velocity

    def set_target(self, *, orientation: np.ndarray, angular_velocity: np.ndarray) -> None:
        """``orientation`` (3, 3) and ``angular_velocity`` [rad/s] (3,), world axes."""
        self._orientation, self._angular_velocity = orientation, angular_velocity

    def follow(self, references: TaskReferences) -> None:
        self.set_target(orientation=references.base_orientation, angular_velocity=references.base_angular_velocity)

    def objective(self, terms, layout):
        error = pin.log3(self._orientation @ terms.base_rotation.T)
        desired = self.pd_acceleration(error, self._angular_velocity - terms.base_angular_velocity)
        return self._objective(terms.base_angular_jacobian, desired - terms.base_angular_drift, slice(0, layout.nv))


class FrameOrientationTask(BaseOrientationTask):
    """A body frame's angular acceleration (world) towards
    ``Kp log(R* Rᵀ) + Kd (ω* − ω)``, with the base orientation's target
    ``R*``, ``ω*`` [rad/s]: e.g. a humanoid's torso kept upright at the
    plan's heading whatever its waist joints do.

    Args:
        frame: Pinocchio frame name (its terms: ``RobotTerms.oriented_frames``).
    """

    name = "torso_orientation"

    def __init__(self, *, frame: str, weight: float, kp: float, kd: float) -> None:
        super().__init__(weight=weight, kp=kp, kd=kd)
        self.frame = frame

    def objective(self, terms, layout):
        frame = terms.oriented_frames[self.frame]
        error = pin.log3(self._orientation @ frame.rotation.T)
        desired = self.pd_acceleration(error, self._angular_velocity - frame.velocity)
        return self._objective(frame.jacobian, desired - frame.drift, slice(0, layout.nv))


class SwingFootTask(AccelerationTask):
    """Linear acceleration of the swinging contacts towards their trajectories:
    ``p̈* + Kp (p* − p) + Kd (ṗ* − ṗ)``; for a flat foot with a target
    orientation ``R*``, also its angular acceleration (world) towards
    ``Kp log(R* Rᵀ) − Kd ω`` (the sole is carried level, at its landing yaw)."""

    name = "swing_foot"

    def __init__(self, *, weight: float, kp: float, kd: float) -> None:
        super().__init__(weight=weight, kp=kp, kd=kd)
        self._targets: Mapping[str, SwingSample] = {}
        self._orientations: Mapping[str, np.ndarray] = {}

    @property
    def targets(self) -> Mapping[str, SwingSample]:
        """Contact name -> its target sample."""
        return self._targets

    @property
    def orientations(self) -> Mapping[str, np.ndarray]:
        """Contact name -> its target sole orientation (3, 3)."""
        return self._orientations

    def set_target(
        self, *, targets: Mapping[str, SwingSample], orientations: Mapping[str, np.ndarray] = MappingProxyType({})
    ) -> None:
        """Contact name -> position [m], velocity [m/s], acceleration [m/s²]
        (world) of each swinging contact with a target; ``orientations``:
        contact name -> target orientation (3, 3) of those also held at an
        orientation (flat feet)."""
        self._targets = targets
        self._orientations = orientations

    def follow(self, references: TaskReferences) -> None:
        self.set_target(targets=references.swing, orientations=references.swing_orientations)

    def objective(self, terms, layout):
        if not self._targets:  # all feet in stance: the common case, kept cheap
            return self._objective(np.zeros((0, layout.nv)), np.zeros(0), slice(0, layout.nv))
        # All swinging feet at once: (n_swing, 3) targets against the stacked contact terms.
        index = terms.contact_index
        ids = [index[name] for name in self._targets]
        samples = np.array(list(self._targets.values()), dtype=float)  # (n_swing, 3 [p, v, a], 3)
        desired = self.pd_acceleration(
            samples[:, 0] - terms.contact_positions[ids],
            samples[:, 1] - terms.contact_velocities[ids, :3],
            feedforward=samples[:, 2],
        )
        a = terms.contact_jacobians[ids, :3].reshape(-1, layout.nv)
        b = (desired - terms.contact_drifts[ids, :3]).ravel()
        if self._orientations:
            a_angular, b_angular = self._orientation_rows(terms)
            a, b = np.concatenate([a, a_angular]), np.concatenate([b, b_angular])
        return self._objective(a, b, slice(0, layout.nv))

    def _orientation_rows(self, terms: RobotTerms) -> tuple[np.ndarray, np.ndarray]:
        """Angular rows ``J_ω v̇ = Kp log(R* Rᵀ) − Kd ω − J̇_ω v`` of the oriented feet."""
        index = terms.contact_index
        ids = [index[name] for name in self._orientations]
        errors = np.array(
            [pin.log3(target @ terms.contact_rotations[i].T) for i, target in zip(ids, self._orientations.values())]
        )
        desired = self.pd_acceleration(errors, -terms.contact_velocities[ids, 3:])
        a = terms.contact_jacobians[ids, 3:].reshape(-1, terms.v.size)
        return a, (desired - terms.contact_drifts[ids, 3:]).ravel()


class PostureTask(FixedHessianTask):
    """Joint accelerations towards ``Kp (q* − q) − Kd q̇`` [rad/s²], ``q*`` the
    nominal posture (Pinocchio joint coordinates [rad])."""

    name = "posture"

    def __init__(self, *, weight: float, kp: float, kd: float, nominal: np.ndarray) -> None:
        super().__init__(weight=weight, kp=kp, kd=kd)
        self.set_target(joint_positions=nominal)

    @property
    def joint_positions(self) -> np.ndarray:
        """Target joint positions ``q*`` [rad]."""
        return self._joint_positions

    def set_target(self, *, joint_positions: np.ndarray) -> None:
        """``q*`` [rad], (n_joints,), Pinocchio joint coordinates."""
        self._joint_positions = np.asarray(joint_positions, dtype=float)

    def objective(self, terms, layout):
        return self._objective(np.eye(layout.nv - 6), self._desired(terms), slice(6, layout.nv))

    def _desired(self, terms) -> np.ndarray:
        return self.pd_acceleration(self._joint_positions - terms.q[7:], -terms.v[6:])

    def add_hessian(self, hessian, layout):
        # A is the identity on the joint block: add to the diagonal directly.
        index = np.arange(6, layout.nv)
        hessian[index, index] += self.weight

    def add_gradient(self, gradient, terms, layout):
        gradient[6 : layout.nv] -= self.weight * self._desired(terms)


class RegularizationTask(FixedHessianTask):
    """``‖x‖²``: keeps the Hessian positive definite (no target)."""

    name = "regularization"

    def objective(self, terms, layout):
        return self._objective(np.eye(layout.size), np.zeros(layout.size), slice(0, layout.size))

    def add_hessian(self, hessian, layout):
        hessian[np.diag_indices(layout.size)] += self.weight

    def add_gradient(self, gradient, terms, layout):
        pass  # b = 0
