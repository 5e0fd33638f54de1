"""Config of the whole-body QP controller (light: imports no Pinocchio/ProxSuite)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat, PositiveInt, model_validator

from layered_locomotion.config.layer import BuildContext, LayerConfig, StrictModel


class WbcWeights(StrictModel):
    """Weights of the QP's least-squares tasks (each on its residual squared).

    Attributes:
        force_normal: MPC contact forces along the contact normal, per corner [1/N²].
        force_tangential: MPC contact forces along the tangents (0: only their
            sum is followed, through the momentum task; see ``ContactForceTask``).
        force_tangential_regularization: tangential forces towards zero.
        momentum_linear: centroidal linear momentum rate (CoM tracking) [s²/(kg m)²].
        momentum_angular: centroidal angular momentum rate.
        base_orientation: base angular acceleration [s⁴/rad²].
        swing: swing-foot linear acceleration [s⁴/m²].
        posture: joint accelerations towards the nominal posture [s⁴/rad²].
        regularization: on all accelerations and forces (keeps the Hessian definite).
    """

    force_normal: NonNegativeFloat = 1e-3
    force_tangential: NonNegativeFloat = 0.0
    force_tangential_regularization: NonNegativeFloat = 1e-4
    momentum_linear: NonNegativeFloat = 1e-2
    momentum_angular: NonNegativeFloat = 1e-2
    base_orientation: NonNegativeFloat = 10.0
    swing: NonNegativeFloat = 10.0
    posture: NonNegativeFloat = 1e-1
    regularization: PositiveFloat = 1e-6


class WbcGains(StrictModel):
    """Feedback gains of the tasks (desired acceleration = ff + Kp e + Kd ė).

    Attributes:
        com_kp, com_kd: CoM position [1/s²] and velocity [1/s].
        angular_momentum_kd: damping of the angular momentum [1/s].
        base_kp, base_kd: base orientation [1/s²], [1/s].
        contact_kp, contact_kd: stance contact stabilisation [1/s²], [1/s].
        swing_kp, swing_kd: swing-foot tracking [1/s²], [1/s].
        posture_kp, posture_kd: joint posture [1/s²], [1/s].
    """

    com_kp: NonNegativeFloat = 50.0
    com_kd: NonNegativeFloat = 14.0
    angular_momentum_kd: NonNegativeFloat = 10.0
    base_kp: NonNegativeFloat = 100.0
    base_kd: NonNegativeFloat = 20.0
    contact_kp: NonNegativeFloat = 0.0
    contact_kd: NonNegativeFloat = 20.0
    swing_kp: NonNegativeFloat = 400.0
    swing_kd: NonNegativeFloat = 40.0
    posture_kp: NonNegativeFloat = 50.0
    posture_kd: NonNegativeFloat = 14.0


class WholeBodyQpConfig(LayerConfig):
    """Task-space inverse dynamics on a ``robot: {kind: model}`` (Pinocchio + ProxSuite).

    Decision variables: joint accelerations ``v̇`` (Pinocchio convention) and the
    world-frame force at each corner of each stance contact. Hard constraints:
    floating-base rows of the dynamics, stance contacts held, linearised
    friction pyramids and normal-force bounds, torque limits. Torques come from
    the actuated rows of the dynamics.

    Attributes:
        weights, gains: see :class:`WbcWeights`, :class:`WbcGains`.
        friction_scale: the pyramid uses ``friction_scale * μ`` (``1/√2`` makes
            the pyramid inscribed in the true cone).
        min_normal_force, max_normal_force: bounds on each corner's normal force [N].
        torque_limit_scale: fraction of the robot's torque limits the QP may use.
        joint_references: also send joint position/velocity references (the
            state predicted half a WBC period ahead with the QP accelerations) for
            the simulator's joint PD.
        max_iterations: ProxQP iteration limit.
        eps_abs: ProxQP absolute tolerance.
    """

    kind: Literal["whole_body_qp"] = "whole_body_qp"
    weights: WbcWeights = Field(default_factory=WbcWeights)
    gains: WbcGains = Field(default_factory=WbcGains)
    friction_scale: PositiveFloat = 0.7
    min_normal_force: NonNegativeFloat = 0.0
    max_normal_force: PositiveFloat = 2000.0
    torque_limit_scale: PositiveFloat = 1.0
    joint_references: bool = True
    max_iterations: PositiveInt = 1000
    eps_abs: PositiveFloat = 1e-6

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
