"""State conversion between MuJoCo and Pinocchio for a floating-base robot.

Conventions (both libraries, as built by this package):

==================  ================================  ====================================
                    MuJoCo ``qpos`` / ``qvel``        Pinocchio ``q`` / ``v``
==================  ================================  ====================================
base position       body origin in world [m]          ``t`` with ``p = p0 + R0 t``
base orientation    quaternion ``w x y z``            quaternion ``x y z w`` of ``R0ᵀ R``
base linear vel.    world frame [m/s]                 base (local) frame [m/s]
base angular vel.   base (local) frame [rad/s]        base (local) frame [rad/s]
joints              angle [rad] / position [m]        same minus the MJCF ``ref`` (if any)
==================  ================================  ====================================

``(R0, p0)`` is the placement of Pinocchio's free-flyer joint in the world: Pinocchio
keeps the MJCF root body's ``pos``/``quat`` there, while MuJoCo's free joint ``qpos``
is the absolute body pose. URDF roots have an identity placement.
"""

from __future__ import annotations

import math

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class PinocchioState(NamedTuple):
    q: FloatArray
    """Configuration, size ``nq``."""
    v: FloatArray
    """Velocity, size ``nv``."""


class MujocoState(NamedTuple):
    qpos: FloatArray
    """Configuration, size ``nq``."""
    qvel: FloatArray
    """Velocity, size ``nv``."""


def _hamilton(a, b) -> tuple:
    """``a ⊗ b`` of ``w x y z`` quaternions given as sequences, as a tuple."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_multiply(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product ``a ⊗ b`` of ``w x y z`` quaternions."""
    return np.array(_hamilton(a, b))


def quat_conjugate(quat: FloatArray) -> FloatArray:
    """Inverse of a unit ``w x y z`` quaternion."""
    return np.array([quat[0], -quat[1], -quat[2], -quat[3]])


def quat_to_matrix(quat: FloatArray) -> FloatArray:
    """Rotation matrix of a unit ``w x y z`` quaternion."""
    w, x, y, z = quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(rotation: FloatArray) -> FloatArray:
    """Unit ``w x y z`` quaternion (``w >= 0``) of a rotation matrix."""
    m = np.asarray(rotation, dtype=float)
    trace = np.trace(m)
    if trace > 0.0:
        s = 2.0 * np.sqrt(1.0 + trace)
        quat = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        quat = np.empty(4)
        quat[0] = (m[k, j] - m[j, k]) / s
        quat[1 + i] = 0.25 * s
        quat[1 + j] = (m[j, i] + m[i, j]) / s
        quat[1 + k] = (m[k, i] + m[i, k]) / s
    quat /= np.linalg.norm(quat)
    return quat if quat[0] >= 0.0 else -quat


class FloatingBaseConvention:
    """Converts states of one robot between MuJoCo and Pinocchio (see module doc).

    Args:
        root_rotation: ``R0``, orientation of Pinocchio's free-flyer placement.
        root_translation: ``p0``, position of Pinocchio's free-flyer placement [m].
        joint_offsets: MuJoCo joint value at Pinocchio's zero (MJCF ``ref``), size ``nq - 7``.
    """

    def __init__(self, *, root_rotation: ArrayLike, root_translation: ArrayLike, joint_offsets: ArrayLike) -> None:
        # Stored as a quaternion so that composing orientations stays exact up to
        # rounding (an identity placement gives exactly (1, 0, 0, 0)).
        self._root_quat = matrix_to_quat(np.asarray(root_rotation, dtype=float))
        self._root_rotation = quat_to_matrix(self._root_quat)
        self._root_translation = np.asarray(root_translation, dtype=float).copy()
        self._joint_offsets = np.asarray(joint_offsets, dtype=float).copy()
        # As Python floats: the same IEEE arithmetic as on NumPy scalars, without
        # their per-operation overhead (these run at the sim rate).
        self._root_quat_inverse = quat_conjugate(self._root_quat).tolist()
        # x - 0.0 is x, bit for bit: no subtraction when every offset is +0; and
        # Iᵀ t is t (up to the sign of a zero): no product for an identity placement.
        self._no_joint_offsets = not self._joint_offsets.any() and not np.signbit(self._joint_offsets).any()
        self._identity_root = bool(np.array_equal(self._root_rotation, np.eye(3)))
        self.nq = 7 + self._joint_offsets.size
        self.nv = 6 + self._joint_offsets.size

    def _check(self, name: str, value: ArrayLike, size: int) -> FloatArray:
        array = np.asarray(value, dtype=float)
        if array.shape != (size,):
            raise ValueError(f"{name} must have shape ({size},), got {array.shape}")
        return array

    def mujoco_to_pinocchio(self, qpos: ArrayLike, qvel: ArrayLike) -> PinocchioState:
        """Pinocchio ``(q, v)`` of a MuJoCo ``(qpos, qvel)``; the base quaternion is normalised."""
        qpos = self._check("qpos", qpos, self.nq)
        qvel = self._check("qvel", qvel, self.nv)
        base = qpos[3:7]
        norm = math.sqrt(base.dot(base))  # np.linalg.norm's own formula
        w, x, y, z = base.tolist()
        quat = (w / norm, x / norm, y / norm, z / norm)
        rotation = quat_to_matrix(quat)
        local_w, local_x, local_y, local_z = _hamilton(self._root_quat_inverse, quat)

        q = np.empty(self.nq)
        offset = qpos[:3] - self._root_translation
        q[:3] = offset if self._identity_root else self._root_rotation.T @ offset
        q[3:7] = (local_x, local_y, local_z, local_w)
        q[7:] = qpos[7:] if self._no_joint_offsets else qpos[7:] - self._joint_offsets

        v = qvel.copy()
        v[:3] = rotation.T @ qvel[:3]
        return PinocchioState(q, v)

    def pinocchio_to_mujoco(self, q: ArrayLike, v: ArrayLike) -> MujocoState:
        """MuJoCo ``(qpos, qvel)`` of a Pinocchio ``(q, v)``."""
        q = self._check("q", q, self.nq)
        v = self._check("v", v, self.nv)
        local_quat = np.array([q[6], q[3], q[4], q[5]])
        quat = quat_multiply(self._root_quat, local_quat)

        qpos = np.empty(self.nq)
        qpos[:3] = self._root_translation + self._root_rotation @ q[:3]
        qpos[3:7] = quat
        qpos[7:] = q[7:] + self._joint_offsets

        qvel = v.copy()
        qvel[:3] = quat_to_matrix(quat / np.linalg.norm(quat)) @ v[:3]
        return MujocoState(qpos, qvel)

    def velocity_map(self, qpos: ArrayLike) -> FloatArray:
        """``T`` with ``v = T qvel`` at ``qpos`` (MuJoCo convention).

        Kinetic energy is convention-independent, so the mass matrices relate by
        ``M_mujoco = Tᵀ M_pinocchio T``; generalized forces by ``tau_mujoco = Tᵀ tau_pinocchio``.
        """
        qpos = self._check("qpos", qpos, self.nq)
        transform = np.eye(self.nv)
        transform[:3, :3] = quat_to_matrix(qpos[3:7] / np.linalg.norm(qpos[3:7])).T
        return transform
