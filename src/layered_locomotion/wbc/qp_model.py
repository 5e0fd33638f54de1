"""The rigid-body quantities one whole-body QP step needs, from Pinocchio."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from layered_locomotion.robots import RobotModel

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def skew(vector: np.ndarray) -> np.ndarray:
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass
class ContactTerms:
    """One contact frame at the current state (world axes, Pinocchio ``v``).

    Attributes:
        position: frame origin [m]; rotation: frame orientation (3, 3).
        jacobian: (6, nv) frame Jacobian, linear rows first (LOCAL_WORLD_ALIGNED).
        drift: (6,) classical acceleration at ``v̇ = 0`` [m/s², rad/s²].
        velocity: (6,) frame velocity [m/s, rad/s].
        corner_jacobians: (n_corners, 3, nv) Jacobians of the corner points.
    """

    position: np.ndarray
    rotation: np.ndarray
    jacobian: np.ndarray
    drift: np.ndarray
    velocity: np.ndarray
    corner_jacobians: np.ndarray


@dataclass
class RobotTerms:
    """Dynamics, centroidal and kinematic terms at ``(q, v)``.

    Attributes:
        q, v: Pinocchio state.
        mass_matrix: (nv, nv) [kg, kg m²]; bias: (nv,) Coriolis + gravity ``h``.
        com: CoM [m]; momentum: (6,) centroidal momentum, linear first, about the CoM.
        centroidal_map: (6, nv) ``A_g``; centroidal_drift: (6,) ``Ȧ_g v``.
        base_rotation: (3, 3); base_angular_jacobian: (3, nv) (world axes);
        base_angular_drift: (3,); base_angular_velocity: (3,) world [rad/s].
        contacts: contact name -> :class:`ContactTerms`.
        gravity_torque: (nv,) generalised gravity ``g(q)``.
    """

    q: np.ndarray
    v: np.ndarray
    mass_matrix: np.ndarray
    bias: np.ndarray
    com: np.ndarray
    momentum: np.ndarray
    centroidal_map: np.ndarray
    centroidal_drift: np.ndarray
    base_rotation: np.ndarray
    base_angular_jacobian: np.ndarray
    base_angular_drift: np.ndarray
    base_angular_velocity: np.ndarray
    contacts: dict[str, ContactTerms]
    gravity_torque: np.ndarray


class RobotTermsBuilder:
    """Evaluates :class:`RobotTerms` on its own ``pin.Data``."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.model = robot.pin_model
        self.data = self.model.createData()
        self.zero_acceleration = np.zeros(self.model.nv)

    def compute(self, q: np.ndarray, v: np.ndarray) -> RobotTerms:
        model, data, robot = self.model, self.data, self.robot
        pin.computeAllTerms(model, data, q, v)  # M (upper triangle), h, J, com, A_g, g(q)
        mass_matrix = np.triu(data.M) + np.triu(data.M, 1).T
        bias = data.nle.copy()
        centroidal_map = data.Ag.copy()
        momentum = data.hg.vector.copy()
        com = data.com[0].copy()
        gravity_torque = data.g.copy()
        # Second-order kinematics with v̇ = 0: every drift term (Ȧ_g v, J̇ v) at once.
        dh = pin.computeCentroidalMomentumTimeVariation(model, data, q, v, self.zero_acceleration)
        centroidal_drift = dh.vector.copy()
        pin.updateFramePlacements(model, data)
        base_rotation = data.oMi[1].rotation.copy()
        base_jacobian = pin.getJointJacobian(model, data, 1, LWA)
        contacts = {}
        for name, frame, corners in zip(robot.contact_names, robot.contact_frame_ids, robot.contact_corners):
            placement = data.oMf[frame]
            jacobian = pin.getFrameJacobian(model, data, frame, LWA)
            acceleration = pin.getFrameClassicalAcceleration(model, data, frame, LWA)
            velocity = pin.getFrameVelocity(model, data, frame, LWA)
            offsets = corners @ placement.rotation.T
            corner_jacobians = np.stack([jacobian[:3] - skew(r) @ jacobian[3:] for r in offsets])
            contacts[name] = ContactTerms(
                position=placement.translation.copy(),
                rotation=placement.rotation.copy(),
                jacobian=jacobian,
                drift=acceleration.vector.copy(),
                velocity=velocity.vector.copy(),
                corner_jacobians=corner_jacobians,
            )
        return RobotTerms(
            q=q,
            v=v,
            mass_matrix=mass_matrix,
            bias=bias,
            com=com,
            momentum=momentum,
            centroidal_map=centroidal_map,
            centroidal_drift=centroidal_drift,
            base_rotation=base_rotation,
            base_angular_jacobian=base_jacobian[3:].copy(),
            base_angular_drift=base_rotation @ data.a[1].angular,
            base_angular_velocity=base_rotation @ data.v[1].angular,
            contacts=contacts,
            gravity_torque=gravity_torque,
        )
