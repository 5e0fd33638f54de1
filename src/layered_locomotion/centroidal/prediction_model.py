"""The rotational part of the MPC's prediction model (``mpc.model``).

Both models share the CoM dynamics (``ṗ = v``, ``v̇ = Σ Γ f + g + d``, per
unit mass) and differ in what carries the rotation:

* :class:`CentroidalMomentumModel` (``centroidal``, the humanoid papers'):
  the angular momentum about the CoM, ``L̇ = τ``; its internal state η is
  ``L`` (per unit mass).
* :class:`SingleRigidBodyModel` (``single_rigid_body``, the paper's
  quadruped model, §IV-C): base Euler angles and body angular velocity of
  one rigid body with the robot's composite inertia at the nominal pose
  (:mod:`~layered_locomotion.centroidal.rigid_body`); η is roll, pitch and the
  Euler rates (yaw left out, as in the paper).

A model declares its state blocks (each ``(3, N+1)``: variables in the knot
transcription, expressions in the condensed one), their parameters, their
rate, their cost and η; the transcriptions and the stable MPC use only this
interface.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar, NamedTuple

import numpy as np

from layered_locomotion.exceptions import SolverError


class InternalState(NamedTuple):
    """η at one knot, for the stable MPC's residual-dynamics constraint.

    Attributes:
        value: the CasADi column η.
        family: constraint family of its rows (``SolverStats.violations``).
        bound_option: name of the stable MPC's option that bounds ‖η‖.
    """

    value: Any
    family: str
    bound_option: str


class OrientationReference(NamedTuple):
    """The plan's base orientation at the knots.

    Attributes:
        heading: yaw [rad], (n,) (``None`` where the plan gives none: hold the measured yaw).
        yaw_rate: [rad/s], (n,).
        pitch: [rad], (n,) (positive: nose down).
    """

    heading: np.ndarray | None
    yaw_rate: np.ndarray
    pitch: np.ndarray


def orientation_reference(com_trajectory: Any, times: np.ndarray) -> OrientationReference:
    """Sample the heading, yaw rate and pitch of a ``ComTrajectory`` at ``times`` [s]."""
    headings = [com_trajectory.heading_at(t) for t in times]
    return OrientationReference(
        heading=None if any(h is None for h in headings) else np.array(headings, float),
        yaw_rate=np.array([com_trajectory.yaw_rate_at(t) for t in times], float),
        pitch=np.array([com_trajectory.pitch_at(t) for t in times], float),
    )


class PredictionModel(ABC):
    """Rotational state, dynamics and cost of the prediction model."""

    name: ClassVar[str]
    blocks: ClassVar[tuple[str, ...]]
    """Names of the state blocks (variables of the knot transcription)."""

    def declare_parameters(self, builder, horizon: int) -> None:
        """Create the parameters: ``self.initial`` (one (3, 1) symbol per block)
        and ``self.reference`` (one (3, N+1) symbol per block)."""
        self.initial = [builder.parameter(f"{block}0", 3) for block in self.blocks]
        self.reference = [builder.parameter(f"{block}_ref", 3, horizon + 1) for block in self.blocks]

    @abstractmethod
    def rate(self, state: list[Any], torque: Any) -> list[Any]:
        """Time derivative of each block at one knot, given the torque of the
        contact forces about the CoM (world axes, per unit mass)."""

    @abstractmethod
    def angular_momentum(self, trajectory: list[Any]) -> Any:
        """(3, N+1) angular momentum about the CoM per unit mass [m²/s], world axes."""

    @abstractmethod
    def add_cost(self, builder, trajectory: list[Any], weights: Any) -> None:
        """Tracking cost of the blocks' trajectories (``weights``: OcpWeights)."""

    @abstractmethod
    def internal_state(self, trajectory: list[Any], knot: int) -> InternalState:
        """η at ``knot``."""

    @abstractmethod
    def parameter_values(
        self, state: Any, reference: Any, *, mass: float, com_trajectory: Any
    ) -> dict[str, np.ndarray]:
        """Values of the initial-state and reference parameters for one solve
        (``reference``: the ``CentroidalReference`` sampled at the knot times;
        ``com_trajectory``: the plan's ``ComTrajectory``, for what else a model
        tracks)."""

    def guess(self, parameters: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Initial guess of the blocks when no previous solution exists: their references."""
        return {block: np.array(parameters[f"{block}_ref"], copy=True) for block in self.blocks}


class CentroidalMomentumModel(PredictionModel):
    """Angular momentum about the CoM as the rotational state (``L̇ = τ``)."""

    name = "centroidal"
    blocks = ("angmom",)

    def rate(self, state, torque):
        return [torque]

    def angular_momentum(self, trajectory):
        return trajectory[0]

    def add_cost(self, builder, trajectory, weights):
        builder.add_least_squares(trajectory[0] - self.reference[0], weights.angular_momentum)

    def internal_state(self, trajectory, knot):
        return InternalState(trajectory[0][:, knot], "angular_momentum", "angular_momentum_bound")

    def parameter_values(self, state, reference, *, mass, com_trajectory):
        return {
            "angmom0": state.centroidal.angular_momentum / mass,
            "angmom_ref": reference.angular_momentum.T / mass,
        }

    def guess(self, parameters):
        return {"angmom": np.zeros_like(parameters["angmom_ref"])}


class SingleRigidBodyModel(PredictionModel):
    """One rigid body: base Euler angles ``euler`` (ZYX: roll, pitch, yaw) [rad]
    and body angular velocity ``omega`` [rad/s].

    Args:
        inertia: body-frame inertia about the CoM per unit mass [m²], (3, 3).

    The references: roll 0, pitch the plan's (``com_trajectory.pitch_at``,
    else 0), yaw the plan's heading (``heading_at``, else the measured yaw),
    angular velocity the heading's rate about the body z axis.
    """

    name = "single_rigid_body"
    blocks = ("euler", "omega")

    def __init__(self, *, inertia: np.ndarray) -> None:
        inertia = np.asarray(inertia, float)
        if inertia.shape != (3, 3) or not np.all(np.linalg.eigvalsh(0.5 * (inertia + inertia.T)) > 0):
            raise ValueError(f"inertia must be a symmetric positive-definite (3, 3) matrix, got {inertia!r}")
        self.inertia = inertia

    def rate(self, state, torque):
        from layered_locomotion.centroidal.rigid_body import angular_velocity_rate, euler_rates

        euler, omega = state
        return [euler_rates(euler, omega), angular_velocity_rate(euler, omega, torque, self.inertia)]

    def angular_momentum(self, trajectory):
        import casadi

        from layered_locomotion.centroidal.rigid_body import euler_rotation

        euler, omega = trajectory
        inertia = casadi.DM(self.inertia)
        columns = [
            casadi.mtimes(euler_rotation(euler[:, k]), casadi.mtimes(inertia, omega[:, k]))
            for k in range(euler.shape[1])
        ]
        return casadi.horzcat(*columns)

    def add_cost(self, builder, trajectory, weights):
        euler, omega = trajectory
        for axis in range(3):
            builder.add_least_squares(euler[axis, :] - self.reference[0][axis, :], weights.orientation[axis])
            builder.add_least_squares(omega[axis, :] - self.reference[1][axis, :], weights.angular_velocity[axis])

    def internal_state(self, trajectory, knot):
        import casadi

        from layered_locomotion.centroidal.rigid_body import euler_rates

        euler, omega = trajectory[0][:, knot], trajectory[1][:, knot]
        return InternalState(casadi.vertcat(euler[0], euler[1], euler_rates(euler, omega)), "base_motion",
                             "base_motion_bound")

    def parameter_values(self, state, reference, *, mass, com_trajectory):
        from layered_locomotion.centroidal.rigid_body import nearest_angle, quaternion_to_rotation, rotation_to_euler

        if state.qpos is None or state.qvel is None:
            raise SolverError(
                "mpc.model 'single_rigid_body' needs the base orientation and angular velocity; "
                "this simulator measures none (qpos/qvel are None)",
                problem="single_rigid_body", status="no_base_state",
            )
        orientation = orientation_reference(com_trajectory, reference.times)
        euler0 = rotation_to_euler(quaternion_to_rotation(state.qpos[3:7]))
        knots = len(orientation.pitch)
        if orientation.heading is None:
            heading = np.full(knots, euler0[2])
        else:
            heading = orientation.heading
            euler0[2] = nearest_angle(euler0[2], float(heading[0]))
        euler_ref = np.vstack([np.zeros(knots), orientation.pitch, heading])
        omega_ref = np.vstack([np.zeros(knots), np.zeros(knots), orientation.yaw_rate])
        return {
            "euler0": euler0,
            "omega0": np.asarray(state.qvel[3:6], float),
            "euler_ref": euler_ref,
            "omega_ref": omega_ref,
        }


def _centroidal(context: Any) -> PredictionModel:
    return CentroidalMomentumModel()


def _single_rigid_body(context: Any) -> PredictionModel:
    from layered_locomotion.centroidal.rigid_body import composite_inertia
    from layered_locomotion.exceptions import ConfigError

    robot_model = getattr(context.robot, "robot_model", None)
    if robot_model is None:
        raise ConfigError(
            "mpc.model 'single_rigid_body' needs a full robot model (robot.kind: model) for its inertia",
            path="mpc.model",
        )
    model = robot_model()
    return SingleRigidBodyModel(inertia=composite_inertia(model) / model.mass)


PREDICTION_MODELS = {"centroidal": _centroidal, "single_rigid_body": _single_rigid_body}
"""``mpc.model`` value -> builder of the model from the layer's BuildContext."""


def build_prediction_model(name: str, context: Any) -> PredictionModel:
    """The prediction model ``name`` (a key of :data:`PREDICTION_MODELS`)."""
    return PREDICTION_MODELS[name](context)
