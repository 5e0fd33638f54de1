"""Config of the whole-body QP controller (light: imports no Pinocchio/ProxSuite).

Each least-squares task has a config class here that builds its task
(:mod:`.qp_tasks`); ``tasks`` lists them by name, ``null`` drops one.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np
from pydantic import Field, NonNegativeFloat, PositiveFloat, PositiveInt, field_validator, model_validator

from layered_locomotion.config.layer import BuildContext, LayerConfig, StrictModel

if TYPE_CHECKING:
    from layered_locomotion.wbc.qp_tasks import Task

PROXSUITE = "proxsuite"
"""``qp_solver`` of the persistent, warm-started ProxQP path (the default)."""


class TaskConfig(StrictModel):
    """Config of one task; :meth:`build` makes the task (importing it lazily)."""

    @abstractmethod
    def build(self, *, mass: float, nominal_joint_positions: np.ndarray) -> "Task":
        """The task. ``mass``: robot mass [kg]; ``nominal_joint_positions``:
        the nominal posture in Pinocchio joint coordinates [rad]."""


class ContactForceTaskConfig(TaskConfig):
    """The MPC's corner forces (see ``ContactForceTask``).

    Attributes:
        normal_weight: along the contact normal, per corner [1/N²].
        tangential_weight: along the tangents (0: only their sum is followed,
            through the momentum task) [1/N²].
        tangential_regularization: tangential forces towards zero [1/N²].
    """

    normal_weight: NonNegativeFloat = 1e-3
    tangential_weight: NonNegativeFloat = 0.0
    tangential_regularization: NonNegativeFloat = 1e-4

    def build(self, *, mass, nominal_joint_positions):
        from layered_locomotion.wbc.qp_tasks import ContactForceTask

        return ContactForceTask(
            normal_weight=self.normal_weight,
            tangential_weight=self.tangential_weight,
            tangential_regularization=self.tangential_regularization,
        )


class MomentumTaskConfig(TaskConfig):
    """Centroidal momentum rate towards the MPC's prediction (see ``MomentumTask``).

    Attributes:
        linear_weight: linear rows (CoM tracking) [s²/(kg m)²].
        angular_weight: angular rows [s²/(kg m²)²].
        com_kp, com_kd: CoM position [1/s²] and velocity [1/s] gains.
        angular_momentum_kd: damping of the angular momentum [1/s].
    """

    linear_weight: NonNegativeFloat = 1e-2
    angular_weight: NonNegativeFloat = 1e-2
    com_kp: NonNegativeFloat = 50.0
    com_kd: NonNegativeFloat = 14.0
    angular_momentum_kd: NonNegativeFloat = 10.0

    def build(self, *, mass, nominal_joint_positions):
        from layered_locomotion.wbc.qp_tasks import MomentumTask

        return MomentumTask(
            mass=mass,
            linear_weight=self.linear_weight,
            angular_weight=self.angular_weight,
            kp=self.com_kp,
            kd=self.com_kd,
            angular_kd=self.angular_momentum_kd,
        )


class PdTaskConfig(TaskConfig):
    """A task with a weight and PD gains; ``task`` names its class in
    :mod:`.qp_tasks`.

    Attributes:
        weight: the task's weight. kp: [1/s²]. kd: [1/s].
    """

    task: ClassVar[str]
    weight: NonNegativeFloat
    kp: NonNegativeFloat
    kd: NonNegativeFloat

    def build(self, *, mass, nominal_joint_positions):
        from layered_locomotion.wbc import qp_tasks

        return getattr(qp_tasks, self.task)(weight=self.weight, kp=self.kp, kd=self.kd)


class BaseOrientationTaskConfig(PdTaskConfig):
    """Base orientation at the plan's heading, yaw rate and pitch
    (``weight`` [s⁴/rad²])."""

    task: ClassVar[str] = "BaseOrientationTask"
    weight: NonNegativeFloat = 10.0
    kp: NonNegativeFloat = 100.0
    kd: NonNegativeFloat = 20.0


class TorsoOrientationTaskConfig(TaskConfig):
    """A body frame (a humanoid's torso) upright at the plan's heading, yaw
    rate and pitch, like the base (``weight`` [s⁴/rad²]).

    Attributes:
        frame: the robot's (Pinocchio) frame name, e.g. ``torso_link`` (G1), ``chest`` (ergoCub).
        weight, kp [1/s²], kd [1/s]: as the base orientation's.
    """

    frame: str
    weight: NonNegativeFloat = 10.0
    kp: NonNegativeFloat = 100.0
    kd: NonNegativeFloat = 20.0

    def build(self, *, mass, nominal_joint_positions):
        from layered_locomotion.wbc.qp_tasks import FrameOrientationTask

        return FrameOrientationTask(frame=self.frame, weight=self.weight, kp=self.kp, kd=self.kd)


class SwingFootTaskConfig(PdTaskConfig):
    """Swinging feet along the plan's swing trajectories (``weight`` [s⁴/m²])."""

    task: ClassVar[str] = "SwingFootTask"
    weight: NonNegativeFloat = 10.0
    kp: NonNegativeFloat = 400.0
    kd: NonNegativeFloat = 40.0


class PostureTaskConfig(PdTaskConfig):
    """Joint accelerations towards the robot's nominal posture (``weight`` [s⁴/rad²])."""

    task: ClassVar[str] = "PostureTask"
    weight: NonNegativeFloat = 1e-1
    kp: NonNegativeFloat = 50.0
    kd: NonNegativeFloat = 14.0

    def build(self, *, mass, nominal_joint_positions):
        from layered_locomotion.wbc.qp_tasks import PostureTask

        return PostureTask(weight=self.weight, kp=self.kp, kd=self.kd, nominal=nominal_joint_positions)


class RegularizationTaskConfig(TaskConfig):
    """``weight ‖x‖²`` on all accelerations and forces: keeps the Hessian definite.

    Attributes:
        weight: [1] (per unit of each variable squared).
    """

    weight: PositiveFloat = 1e-6

    def build(self, *, mass, nominal_joint_positions):
        from layered_locomotion.wbc.qp_tasks import RegularizationTask

        return RegularizationTask(weight=self.weight)


class WbcTasks(StrictModel):
    """The QP's least-squares tasks, by name; ``null`` drops a task (the
    regularisation stays: the QP needs a definite Hessian). Stacked in the
    order of the fields."""

    contact_force: ContactForceTaskConfig | None = Field(default_factory=ContactForceTaskConfig)
    momentum: MomentumTaskConfig | None = Field(default_factory=MomentumTaskConfig)
    base_orientation: BaseOrientationTaskConfig | None = Field(default_factory=BaseOrientationTaskConfig)
    torso_orientation: TorsoOrientationTaskConfig | None = None
    swing_foot: SwingFootTaskConfig | None = Field(default_factory=SwingFootTaskConfig)
    posture: PostureTaskConfig | None = Field(default_factory=PostureTaskConfig)
    regularization: RegularizationTaskConfig = Field(default_factory=RegularizationTaskConfig)

    def enabled(self) -> dict[str, TaskConfig]:
        """Name -> config of the tasks in use, in stacking order."""
        return {name: getattr(self, name) for name in type(self).model_fields if getattr(self, name) is not None}


class HeldContactGains(StrictModel):
    """Gains of the stance contacts' hard constraint ``J v̇ + J̇ v = −Kd ẋ − Kp e``.

    Attributes:
        kp: pose error to the planned placement [1/s²]. kd: contact velocity [1/s].
    """

    kp: NonNegativeFloat = 0.0
    kd: NonNegativeFloat = 20.0


class WholeBodyQpConfig(LayerConfig):
    """Task-space inverse dynamics on a ``robot: {kind: model}`` (Pinocchio + a QP solver).

    Decision variables: joint accelerations ``v̇`` (Pinocchio convention) and the
    world-frame force at each corner of each stance contact. Hard constraints:
    floating-base rows of the dynamics, stance contacts held, linearised
    friction pyramids and normal-force bounds, torque limits. Torques come from
    the actuated rows of the dynamics.

    Attributes:
        tasks: see :class:`WbcTasks`.
        held_contacts: see :class:`HeldContactGains`.
        friction_scale: the pyramid uses ``friction_scale * μ`` (``1/√2`` makes
            the pyramid inscribed in the true cone).
        min_normal_force, max_normal_force: bounds on each corner's normal force [N].
        contact_ramp_s: length of the normal-force ramps at touchdown and
            lift-off [s]: during the first and the last ``contact_ramp_s`` of
            a stance phase the contact's corners together carry at most
            ``contact_ramp_force`` times the fraction of the ramp gone (0 at
            the switch), so a contact's force changes by at most
            ``contact_ramp_force · dt / contact_ramp_s`` over a WBC period
            ``dt`` when it switches. A phase starting at t <= 0 (the robot
            starts on it) has no touchdown ramp. 0: no ramps.
        contact_ramp_force: the ramps' full force [N]; ``None``: the robot's weight.
        torque_limit_scale: fraction of the robot's torque limits the QP may use.
        joint_references: also send joint position/velocity references (the
            state predicted half a WBC period ahead with the QP accelerations) for
            the simulator's joint PD.
        qp_solver: ``proxsuite`` (default: one persistent, warm-started ProxQP
            per stance set) or the name of any solver ``qpsolvers`` has
            installed (``qpsolvers.available_solvers``), called through
            ``qpsolvers.solve_problem`` each tick.
        qp_solver_options: keyword arguments passed to that qpsolvers solver
            (its own option names, e.g. ``eps_abs``); not used with ``proxsuite``.
        max_iterations: ProxQP iteration limit (``proxsuite``).
        eps_abs: ProxQP absolute tolerance (``proxsuite``).
    """

    kind: Literal["whole_body_qp"] = "whole_body_qp"
    tasks: WbcTasks = Field(default_factory=WbcTasks)
    held_contacts: HeldContactGains = Field(default_factory=HeldContactGains)
    friction_scale: PositiveFloat = 0.7
    min_normal_force: NonNegativeFloat = 0.0
    max_normal_force: PositiveFloat = 2000.0
    contact_ramp_s: NonNegativeFloat = 0.0
    contact_ramp_force: PositiveFloat | None = None
    torque_limit_scale: PositiveFloat = 1.0
    joint_references: bool = True
    qp_solver: str = PROXSUITE
    qp_solver_options: dict[str, float | int | bool | str] = Field(default_factory=dict)
    max_iterations: PositiveInt = 1000
    eps_abs: PositiveFloat = 1e-6

    @model_validator(mode="before")
    @classmethod
    def _tasks_hold_weights_and_gains(cls, data: Any) -> Any:
        if isinstance(data, dict) and ("weights" in data or "gains" in data):
            raise ValueError(
                "whole_body_qp has no `weights` or `gains`: each task's weight and gains sit under "
                "`tasks.<task>` (e.g. tasks.posture.weight, tasks.momentum.com_kp), the stance "
                "contacts' gains under `held_contacts`"
            )
        return data

    @field_validator("qp_solver")
    @classmethod
    def _known_solver(cls, name: str) -> str:
        if name == PROXSUITE:
            return name  # no import: reading a default config stays light
        from layered_locomotion.wbc.qp_backends import installed_qpsolvers

        installed = installed_qpsolvers()
        if name not in installed:
            raise ValueError(
                f"QP solver {name!r} is not {PROXSUITE!r} nor a solver qpsolvers has installed; "
                f"available: {', '.join([PROXSUITE, *installed])}"
            )
        return name

    @model_validator(mode="after")
    def _check_bounds(self) -> "WholeBodyQpConfig":
        if self.min_normal_force > self.max_normal_force:
            raise ValueError(
                f"min_normal_force = {self.min_normal_force} N exceeds max_normal_force = {self.max_normal_force} N"
            )
        return self

    def build(self, context: BuildContext):
        from layered_locomotion.wbc.qp_controller import WholeBodyQp

        return WholeBodyQp(self, context)
