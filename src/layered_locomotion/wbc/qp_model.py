"""The rigid-body quantities one whole-body QP step needs, from Pinocchio.

Speed matters here (the controller runs at the WBC rate): Pinocchio's
algorithms take a few µs, the numpy glue around them is what costs. So every
algorithm runs once, the contacts' quantities are stacked in arrays (one numpy
operation for all contacts or corners rather than one per contact), and the
generalised gravity, needed only by the controller's fallback, is computed on
demand (:meth:`RobotTermsBuilder.gravity_torque`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from layered_locomotion.exceptions import ModelError
from layered_locomotion.robots import RobotModel

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass
class ContactTerms:
    """One contact frame at the current state (world axes, Pinocchio ``v``).

    Views into the stacked arrays of :class:`RobotTerms`.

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
class FrameOrientation:
    """A body frame's orientation terms (world axes, Pinocchio ``v``).

    Attributes:
        rotation: (3, 3). jacobian: (3, nv) angular rows (LOCAL_WORLD_ALIGNED).
        drift: (3,) angular acceleration at ``v̇ = 0`` [rad/s²].
        velocity: (3,) angular velocity [rad/s].
    """

    rotation: np.ndarray
    jacobian: np.ndarray
    drift: np.ndarray
    velocity: np.ndarray


@dataclass
class RobotTerms:
    """Dynamics, centroidal and kinematic terms at ``(q, v)``.

    Contact quantities are stacked in the robot's ``contact_names`` order
    (index ``i``); corners of all contacts are stacked contact after contact.

    Attributes:
        q, v: Pinocchio state.
        mass_matrix: (nv, nv) [kg, kg m²]; bias: (nv,) Coriolis + gravity ``h``.
        com: CoM [m]; momentum: (6,) centroidal momentum, linear first, about the CoM.
        centroidal_map: (6, nv) ``A_g``; centroidal_drift: (6,) ``Ȧ_g v``.
        base_rotation: (3, 3); base_angular_jacobian: (3, nv) (world axes);
        base_angular_drift: (3,); base_angular_velocity: (3,) world [rad/s].
        contact_positions: (n_contacts, 3); contact_rotations: (n_contacts, 3, 3).
        contact_jacobians: (n_contacts, 6, nv); contact_drifts, contact_velocities:
            (n_contacts, 6) (see :class:`ContactTerms`).
        corner_jacobians: (3 n_corners, nv) linear Jacobians of all corner points.
        contact_index: contact name -> ``i``; corner_rows: contact name -> its
            rows of ``corner_jacobians``.
        oriented_frames: frame name -> :class:`FrameOrientation` of each
            frame the builder was asked for (``orientation_frames``).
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
    contact_positions: np.ndarray
    contact_rotations: np.ndarray
    contact_jacobians: np.ndarray
    contact_drifts: np.ndarray
    contact_velocities: np.ndarray
    corner_jacobians: np.ndarray
    contact_index: dict[str, int]
    corner_rows: dict[str, slice]
    oriented_frames: dict[str, "FrameOrientation"] = field(default_factory=dict)

    def contact(self, name: str) -> ContactTerms:
        """The terms of one contact (views, no copy)."""
        i = self.contact_index[name]
        return ContactTerms(
            position=self.contact_positions[i],
            rotation=self.contact_rotations[i],
            jacobian=self.contact_jacobians[i],
            drift=self.contact_drifts[i],
            velocity=self.contact_velocities[i],
            corner_jacobians=self.corner_jacobians[self.corner_rows[name]].reshape(-1, 3, self.v.size),
        )


class RobotTermsBuilder:
    """Evaluates :class:`RobotTerms` on its own ``pin.Data``.

    The arrays of the terms (but ``q``, ``v``) are views of that ``pin.Data``
    or buffers of the builder (copying them would cost more than computing
    them): they are valid until the next :meth:`compute`, which overwrites them.
    """

    def __init__(self, robot: RobotModel, *, orientation_frames: tuple[str, ...] = ()) -> None:
        """``orientation_frames``: names of Pinocchio frames whose
        :class:`FrameOrientation` each :meth:`compute` adds."""
        self.robot = robot
        self.model = robot.pin_model
        unknown = [name for name in orientation_frames if not self.model.existFrame(name)]
        if unknown:
            raise ModelError(f"robot {robot.name!r} has no frames {unknown}")
        self.oriented_frames = {name: self.model.getFrameId(name) for name in orientation_frames}
        self.data = self.model.createData()
        self.zero_acceleration = np.zeros(self.model.nv)
        self.frames = tuple(robot.contact_frame_ids)
        self.contact_index = {name: i for i, name in enumerate(robot.contact_names)}
        counts = [len(c) for c in robot.contact_corners]
        starts = np.concatenate([[0], np.cumsum(counts)]) * 3
        self.corner_rows = {n: slice(int(a), int(b)) for n, a, b in zip(robot.contact_names, starts[:-1], starts[1:])}
        # Corner k belongs to contact corner_contact[k], at corner_local[k] in its frame.
        self.corner_contact = np.repeat(np.arange(len(counts)), counts)
        self.corner_local = np.concatenate([np.asarray(c, float) for c in robot.contact_corners])[:, :, None]
        self._init_corner_map()
        # Buffers the terms point to (see the class doc).
        count, nv = len(self.frames), self.model.nv
        self.placements = np.zeros((count, 4, 4))
        self.jacobians = np.zeros((count, 6, nv))
        self.drifts = np.zeros((count, 6))
        self.base_angular_jacobian = np.zeros((3, nv))

    def _init_corner_map(self) -> None:
        """The map of :meth:`_corner_jacobians`: row block k is ``[I, −[r_k]×]`` in the
        columns of corner k's contact, ``r_k = R p_k`` its world offset.

        The ``−[r_k]×`` entries are linear in the contact rotations ``R``:
        ``offset_map`` gives them from the flattened (n_contacts, 4, 4)
        placements in one product. ``None`` when every corner is at its
        frame's origin (the map is then constant)."""
        corners = self.corner_contact.size
        self.corner_map = np.zeros((3 * corners, 6 * len(self.frames)))
        self.offset_map = np.zeros((6 * corners, 16 * len(self.frames)))
        rows, columns = [], []
        # −[r]× = [[0, z, −y], [−z, 0, x], [y, −x, 0]]: (row, column, component of r, sign).
        entries = ((0, 1, 2, 1.0), (0, 2, 1, -1.0), (1, 0, 2, -1.0), (1, 2, 0, 1.0), (2, 0, 1, 1.0), (2, 1, 0, -1.0))
        for k, (contact, local) in enumerate(zip(self.corner_contact, self.corner_local[:, :, 0])):
            self.corner_map[3 * k : 3 * k + 3, 6 * contact : 6 * contact + 3] = np.eye(3)
            for e, (row, column, component, sign) in enumerate(entries):
                rows.append(3 * k + row)
                columns.append(6 * contact + 3 + column)
                # r[component] = Σ_j R[component, j] p[j], R[i, j] at flat index 16 c + 4 i + j.
                start = 16 * contact + 4 * component
                self.offset_map[6 * k + e, start : start + 3] = sign * local
        self.offset_entries = (np.array(rows), np.array(columns))
        if not np.any(self.corner_local):
            self.offset_map = None

    def compute(self, q: np.ndarray, v: np.ndarray) -> RobotTerms:
        model, data = self.model, self.data
        # Each algorithm once: CRBA (the Python binding fills both triangles of M),
        # RNEA at v̇ = 0 (h), CCRBA (A_g, h_g, CoM); last, the kinematics at
        # (q, v, v̇ = 0) with Ȧ_g v, whose placements and accelerations the
        # Jacobians, frames and drifts reuse.
        mass_matrix = pin.crba(model, data, q)
        bias = pin.nonLinearEffects(model, data, q, v)
        centroidal_map = pin.ccrba(model, data, q, v)
        momentum = data.hg.vector
        com = data.com[0]
        centroidal_drift = pin.computeCentroidalMomentumTimeVariation(model, data, q, v, self.zero_acceleration).vector
        pin.computeJointJacobians(model, data)
        pin.updateFramePlacements(model, data)
        base_rotation = data.oMi[1].rotation
        placements, jacobians, drifts = self._contact_frames()
        rotations = placements[:, :3, :3]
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
            # Free flyer: ω_world = R ω_base.
            base_angular_jacobian=self._base_angular_jacobian(base_rotation),
            base_angular_drift=base_rotation @ data.a[1].angular,
            base_angular_velocity=base_rotation @ v[3:6],
            contact_positions=placements[:, :3, 3],
            contact_rotations=rotations,
            contact_jacobians=jacobians,
            contact_drifts=drifts,
            contact_velocities=jacobians @ v,
            corner_jacobians=self._corner_jacobians(),
            contact_index=self.contact_index,
            corner_rows=self.corner_rows,
            oriented_frames=self._frame_orientations(v),
        )

    def _frame_orientations(self, v: np.ndarray) -> dict[str, FrameOrientation]:
        """The asked frames' orientation terms (after the kinematics of :meth:`compute`)."""
        model, data, terms = self.model, self.data, {}
        for name, frame in self.oriented_frames.items():
            jacobian = pin.getFrameJacobian(model, data, frame, LWA)[3:].copy()
            terms[name] = FrameOrientation(
                rotation=data.oMf[frame].rotation.copy(),
                jacobian=jacobian,
                drift=pin.getFrameClassicalAcceleration(model, data, frame, LWA).angular.copy(),
                velocity=jacobian @ v,
            )
        return terms

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity ``g(q)`` (nv,) (the fallback's first command)."""
        return pin.computeGeneralizedGravity(self.model, self.model.createData(), q).copy()

    # ------------------------------------------------------------------ pieces

    def _base_angular_jacobian(self, base_rotation) -> np.ndarray:
        self.base_angular_jacobian[:, 3:6] = base_rotation
        return self.base_angular_jacobian

    def _contact_frames(self):
        """Placements (homogeneous), LOCAL_WORLD_ALIGNED Jacobians and drifts of all contact frames."""
        model, data = self.model, self.data
        for i, frame in enumerate(self.frames):
            self.placements[i] = data.oMf[frame].homogeneous
            self.jacobians[i] = pin.getFrameJacobian(model, data, frame, LWA)
            self.drifts[i] = pin.getFrameClassicalAcceleration(model, data, frame, LWA).vector
        return self.placements, self.jacobians, self.drifts

    def _corner_jacobians(self) -> np.ndarray:
        """``J_lin − [r]× J_ang`` for every corner at once (``r``: its world offset),
        as one product of a (3 n_corners, 6 n_contacts) map with the stacked frame Jacobians."""
        if self.offset_map is not None:
            self.corner_map[self.offset_entries] = self.offset_map @ self.placements.reshape(-1)
        return self.corner_map @ self.jacobians.reshape(-1, self.model.nv)
