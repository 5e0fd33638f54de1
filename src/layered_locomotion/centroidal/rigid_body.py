"""Single-rigid-body rotational dynamics with ZYX Euler angles.

The body is the whole robot frozen at its nominal pose: its orientation is
the base's, ``R = R_z(ψ) R_y(θ) R_x(φ)`` for Euler angles ``Θ = (φ, θ, ψ)``
(roll, pitch, yaw) [rad], its angular velocity ``ω`` is expressed in the body
frame [rad/s], and its inertia about the CoM is the composite rigid-body
inertia at the nominal pose (body frame, constant)::

    Θ̇ = E(Θ)⁻¹ ω
    I ω̇ = Rᵀ τ − ω × I ω

where ``τ`` is the torque of the contact forces about the CoM, world axes.
The angular momentum about the CoM is ``R I ω`` (world axes).

The symbolic functions take CasADi column vectors; the NumPy ones serve the
measured state and the tests.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def euler_rotation(euler: Any) -> Any:
    """``R_z(ψ) R_y(θ) R_x(φ)`` of CasADi Euler angles ``(φ, θ, ψ)`` [rad], (3, 3)."""
    import casadi

    roll, pitch, yaw = euler[0], euler[1], euler[2]
    cr, sr, cp, sp, cy, sy = (casadi.cos(roll), casadi.sin(roll), casadi.cos(pitch), casadi.sin(pitch),
                              casadi.cos(yaw), casadi.sin(yaw))
    return casadi.vertcat(
        casadi.horzcat(cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        casadi.horzcat(sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        casadi.horzcat(-sp, cp * sr, cp * cr),
    )


def euler_rates(euler: Any, angular_velocity: Any) -> Any:
    """``Θ̇ = E(Θ)⁻¹ ω`` [rad/s] of CasADi Euler angles [rad] and body angular
    velocity [rad/s] (singular at pitch ±π/2)."""
    import casadi

    roll, pitch = euler[0], euler[1]
    wx, wy, wz = angular_velocity[0], angular_velocity[1], angular_velocity[2]
    cr, sr, cp, tp = casadi.cos(roll), casadi.sin(roll), casadi.cos(pitch), casadi.tan(pitch)
    return casadi.vertcat(
        wx + sr * tp * wy + cr * tp * wz,
        cr * wy - sr * wz,
        (sr * wy + cr * wz) / cp,
    )


def angular_velocity_rate(euler: Any, angular_velocity: Any, torque: Any, inertia: np.ndarray) -> Any:
    """``ω̇ = I⁻¹ (Rᵀ τ − ω × I ω)`` [rad/s²] (CasADi).

    Args:
        euler: Euler angles [rad], (3, 1).
        angular_velocity: body angular velocity [rad/s], (3, 1).
        torque: torque about the CoM, world axes, (3, 1) [N m] (per unit mass
            with ``inertia`` per unit mass).
        inertia: body-frame inertia about the CoM, (3, 3) [kg m²] (or per unit mass).
    """
    import casadi

    inertia_dm = casadi.DM(inertia)
    body_torque = casadi.mtimes(euler_rotation(euler).T, torque)
    gyroscopic = casadi.cross(angular_velocity, casadi.mtimes(inertia_dm, angular_velocity))
    return casadi.mtimes(casadi.DM(np.linalg.inv(inertia)), body_torque - gyroscopic)


def rotation_to_euler(rotation: np.ndarray) -> np.ndarray:
    """ZYX Euler angles ``(φ, θ, ψ)`` [rad] of a rotation matrix, θ in [−π/2, π/2]."""
    rotation = np.asarray(rotation, float)
    pitch = -np.arcsin(np.clip(rotation[2, 0], -1.0, 1.0))
    roll = np.arctan2(rotation[2, 1], rotation[2, 2])
    yaw = np.arctan2(rotation[1, 0], rotation[0, 0])
    return np.array([roll, pitch, yaw])


def quaternion_to_rotation(quaternion: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion ``(w, x, y, z)`` (MuJoCo's order)."""
    w, x, y, z = np.asarray(quaternion, float) / np.linalg.norm(quaternion)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def euler_to_rotation(euler: np.ndarray) -> np.ndarray:
    """NumPy ``R_z(ψ) R_y(θ) R_x(φ)``."""
    roll, pitch, yaw = np.asarray(euler, float)
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def nearest_angle(angle: float, reference: float) -> float:
    """``angle`` [rad] shifted by a multiple of 2π to lie within π of ``reference``."""
    return float(reference + np.remainder(angle - reference + np.pi, 2 * np.pi) - np.pi)


def composite_inertia(robot_model: Any) -> np.ndarray:
    """Composite rigid-body inertia about the CoM at the nominal pose, in the
    base frame [kg m²], (3, 3), from Pinocchio (``RobotModel``)."""
    import pinocchio as pin

    qpos = robot_model.nominal_configuration()
    q, v = robot_model.mujoco_to_pinocchio(qpos, np.zeros(robot_model.nv))
    data = robot_model.pin_model.createData()
    pin.ccrba(robot_model.pin_model, data, q, np.zeros_like(v))
    # Ig is about the CoM with world axes; the nominal base (MuJoCo's free body)
    # is upright with zero yaw, so world axes are the base's.
    return np.array(data.Ig.inertia, dtype=float)
