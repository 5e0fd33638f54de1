"""A robot as both a MuJoCo model (for simulation) and a Pinocchio model (for
control), built from one :class:`RobotDescription` and checked to agree."""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from layered_locomotion.exceptions import ModelError
from layered_locomotion.robots import mujoco_scene
from layered_locomotion.robots.consistency import (
    check_floating_base_structure,
    check_pinocchio_floating_base,
    check_same_dynamics,
    compare_joint_names,
)
from layered_locomotion.robots.conventions import (
    FloatArray,
    FloatingBaseConvention,
    MujocoState,
    PinocchioState,
)
from layered_locomotion.robots.description import ContactDescription, RobotDescription
from layered_locomotion.robots.joint_values import expand_per_joint
from layered_locomotion.robots.sources import ModelFile, ModelFormat, locate_model_file
from layered_locomotion.robots.urdf_to_mjcf import mjspec_from_urdf, parse_urdf

CONTACT_FRAME_SUFFIX = "_contact"
"""Pinocchio operational frames ``<contact name>_contact`` are added at each contact point."""


class ContactPositions(NamedTuple):
    """World positions of the contacts, in ``contact_names`` order."""

    points: FloatArray
    """Contact points, shape ``(n_contacts, 3)`` [m]."""
    corners: tuple[FloatArray, ...]
    """Per contact, its corners, shape ``(n_corners, 3)`` [m]."""


class _Models(NamedTuple):
    mj_model: mujoco.MjModel
    pin_model: pin.Model
    joint_names: list[str]
    torque_limits: dict[str, float]


class RobotModel:
    """Matching MuJoCo and Pinocchio models of a floating-base robot.

    Build it with :meth:`from_description` or :func:`load_robot`. Vectors indexed by
    joint follow :attr:`joint_names`, which is the joint order of both models and
    of the MuJoCo actuators (``data.ctrl`` is the joint torque [N m]).

    ``mj_model`` contains the robot, a ``floor`` plane and the contact collision
    geoms; ``pin_model`` contains the robot plus one operational frame per contact
    (``<name>_contact``, at the contact point, oriented like its body).
    """

    def __init__(self, *, description: RobotDescription, model_file: ModelFile, models: _Models) -> None:
        self.description = description
        self.model_file = model_file
        self.mj_model: mujoco.MjModel = models.mj_model
        self.pin_model: pin.Model = models.pin_model
        self.joint_names: tuple[str, ...] = tuple(models.joint_names)

        placement = self.pin_model.jointPlacements[1]
        self.convention = FloatingBaseConvention(
            root_rotation=placement.rotation,
            root_translation=placement.translation,
            # MuJoCo's joint zero is the MJCF 'ref' (qpos0), Pinocchio's is 0.
            joint_offsets=self.mj_model.qpos0[7:],
        )
        check_same_dynamics(self.mj_model, self.pin_model, self.convention, path=model_file.path)

        self.contact_names: tuple[str, ...] = tuple(c.name for c in description.contacts)
        self.contact_body_ids: tuple[int, ...] = tuple(
            self._mujoco_body_id(c) for c in description.contacts
        )
        self.contact_offsets: FloatArray = np.array([c.offset for c in description.contacts], dtype=float)
        self.contact_corners: tuple[FloatArray, ...] = tuple(
            np.array(c.corners, dtype=float) for c in description.contacts
        )
        self.contact_geom_ids: tuple[tuple[int, ...], ...] = tuple(
            self._contact_geom_ids(c, body) for c, body in zip(description.contacts, self.contact_body_ids)
        )
        self.contact_frame_ids: tuple[int, ...] = tuple(self._add_contact_frame(c) for c in description.contacts)
        self.ground_contact_body_ids: tuple[int, ...] = tuple(
            self._body_id(name, what="ground_contact_bodies") for name in description.ground_contact_bodies
        )
        # Created after the contact frames were added, so that it has room for them.
        self.pin_data: pin.Data = self.pin_model.createData()

        names = self.joint_names
        self.torque_limits: FloatArray = np.array([models.torque_limits[n] for n in names])
        lower = np.full(len(names), -np.inf)
        upper = np.full(len(names), np.inf)
        for i in range(len(names)):
            if self.mj_model.jnt_limited[i + 1]:
                lower[i], upper[i] = self.mj_model.jnt_range[i + 1]
        self.joint_position_lower: FloatArray = lower
        self.joint_position_upper: FloatArray = upper
        gains = description.joint_gains
        self.joint_kp: FloatArray = np.zeros(len(names))
        self.joint_kd: FloatArray = np.zeros(len(names))
        if gains is not None:
            kp = expand_per_joint(gains.kp, names, what="joint_gains.kp", default=None)
            kd = expand_per_joint(gains.kd, names, what="joint_gains.kd", default=None)
            self.joint_kp = np.array([kp[n] for n in names])
            self.joint_kd = np.array([kd[n] for n in names])
        self._nominal_qpos = self._build_nominal_configuration()

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_description(cls, description: RobotDescription) -> RobotModel:
        """Locate, load and cross-check the models of ``description``.

        Raises:
            ModelError: missing or malformed model file, unknown body/geom/joint name,
                or MuJoCo and Pinocchio disagreeing about the robot.
        """
        model_file = locate_model_file(description.source)
        if model_file.format is ModelFormat.URDF:
            models = _load_urdf(description, model_file)
        else:
            models = _load_mjcf(description, model_file)
        return cls(description=description, model_file=model_file, models=models)

    def _mujoco_body_id(self, contact: ContactDescription) -> int:
        body = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_BODY, contact.frame)
        if body < 0:  # pragma: no cover - the spec edits already checked the name
            raise ModelError(f"contact {contact.name!r}: no MuJoCo body {contact.frame!r}")
        return int(body)

    def _body_id(self, name: str, *, what: str) -> int:
        body = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body <= 0:
            names = [self.mj_model.body(i).name for i in range(1, self.mj_model.nbody)]
            raise ModelError(f"{what}: no body named {name!r} in the MuJoCo model; bodies: {names}")
        return int(body)

    def _contact_geom_ids(self, contact: ContactDescription, body: int) -> tuple[int, ...]:
        m = self.mj_model
        if contact.collision_geoms is None:
            return tuple(
                g for g in range(m.ngeom) if m.geom_bodyid[g] == body and (m.geom_contype[g] or m.geom_conaffinity[g])
            )
        return tuple(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name) for name in contact.collision_geoms)

    def _add_contact_frame(self, contact: ContactDescription) -> int:
        model = self.pin_model
        if not model.existFrame(contact.frame, pin.FrameType.BODY):
            bodies = sorted(f.name for f in model.frames if f.type == pin.FrameType.BODY)
            raise ModelError(
                f"contact {contact.name!r}: no Pinocchio body frame {contact.frame!r}; bodies: {bodies}"
            )
        name = contact.name + CONTACT_FRAME_SUFFIX
        if model.existFrame(name):
            raise ModelError(f"contact {contact.name!r}: the model already has a frame named {name!r}")
        body_id = model.getFrameId(contact.frame, pin.FrameType.BODY)
        body = model.frames[body_id]
        placement = body.placement * pin.SE3(np.eye(3), np.asarray(contact.offset, dtype=float))
        return int(model.addFrame(pin.Frame(name, body.parentJoint, body_id, placement, pin.FrameType.OP_FRAME)))

    def _build_nominal_configuration(self) -> FloatArray:
        posture = expand_per_joint(
            self.description.nominal_posture, self.joint_names, what="nominal_posture", default=lambda _: 0.0
        )
        outside = {
            name: (posture[name], (float(lo), float(hi)))
            for name, lo, hi in zip(self.joint_names, self.joint_position_lower, self.joint_position_upper)
            if not lo <= posture[name] <= hi
        }
        if outside:
            raise ModelError(
                f"robot {self.name!r}: nominal_posture is outside the joint limits "
                f"(name: (angle, (lower, upper))): {outside}"
            )
        qpos = self.mj_model.qpos0.copy()
        if self.description.base_height is not None:
            qpos[:3] = (0.0, 0.0, self.description.base_height)
        qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        qpos[7:] = [posture[name] for name in self.joint_names]
        return qpos

    # ------------------------------------------------------------------ properties

    @property
    def name(self) -> str:
        return self.description.name

    @property
    def nq(self) -> int:
        return int(self.mj_model.nq)

    @property
    def nv(self) -> int:
        return int(self.mj_model.nv)

    @property
    def nu(self) -> int:
        """Number of actuated joints (= actuators)."""
        return len(self.joint_names)

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(np.sum(self.mj_model.body_mass))

    @property
    def friction(self) -> float:
        """Foot/ground friction coefficient."""
        return self.description.friction

    # ------------------------------------------------------------------ states

    def nominal_configuration(self) -> FloatArray:
        """MuJoCo ``qpos``: base at ``(0, 0, base_height)`` [m], upright, joints at the
        nominal posture [rad]."""
        return self._nominal_qpos.copy()

    def mujoco_to_pinocchio(self, qpos: ArrayLike, qvel: ArrayLike) -> PinocchioState:
        """Pinocchio ``(q, v)`` of a MuJoCo state (see :mod:`.conventions`)."""
        return self.convention.mujoco_to_pinocchio(qpos, qvel)

    def pinocchio_to_mujoco(self, q: ArrayLike, v: ArrayLike) -> MujocoState:
        """MuJoCo ``(qpos, qvel)`` of a Pinocchio state (see :mod:`.conventions`)."""
        return self.convention.pinocchio_to_mujoco(q, v)

    def velocity_map(self, qpos: ArrayLike) -> FloatArray:
        """``T`` with ``v_pinocchio = T qvel_mujoco``; ``M_mujoco = Tᵀ M_pinocchio T``."""
        return self.convention.velocity_map(qpos)

    # ------------------------------------------------------------------ contacts

    def editable_spec(self) -> mujoco.MjSpec:
        """A fresh spec of this robot's MuJoCo scene (robot, floor, contact
        geoms, motors with this model's torque limits), for adding scenario
        elements before compiling."""
        spec = _read_spec(self.model_file, self.pin_model)
        actuation = _scene_edits(spec, self.description, self.model_file, list(self.joint_names))
        limits = dict(zip(self.joint_names, (float(x) for x in self.torque_limits)))
        mujoco_scene.set_motors(spec, list(self.joint_names), limits, existing=actuation.kept)
        return spec

    def corners(self) -> dict[str, FloatArray]:
        """Contact name -> corners in the contact frame [m], shape ``(n, 3)``
        (the interface of ``layered_locomotion.config.robot.robot_corners``)."""
        return {name: corners.copy() for name, corners in zip(self.contact_names, self.contact_corners)}

    def contact_positions_pinocchio(self, q: ArrayLike, *, data: pin.Data | None = None) -> ContactPositions:
        """World contact points and corners at Pinocchio configuration ``q``.

        Runs ``framesForwardKinematics`` on ``data`` (default: :attr:`pin_data`).
        """
        data = self.pin_data if data is None else data
        pin.framesForwardKinematics(self.pin_model, data, np.asarray(q, dtype=float))
        points, corners = [], []
        for frame, local in zip(self.contact_frame_ids, self.contact_corners):
            placement = data.oMf[frame]
            points.append(placement.translation.copy())
            corners.append(placement.translation + local @ placement.rotation.T)
        return ContactPositions(np.array(points), tuple(corners))

    def contact_positions_mujoco(self, data: mujoco.MjData) -> ContactPositions:
        """World contact points and corners of ``data``, whose kinematics must be
        current (after ``mj_forward`` or ``mj_kinematics``)."""
        points, corners = [], []
        for body, offset, local in zip(self.contact_body_ids, self.contact_offsets, self.contact_corners):
            rotation = data.xmat[body].reshape(3, 3)
            point = data.xpos[body] + rotation @ offset
            points.append(point)
            corners.append(point + local @ rotation.T)
        return ContactPositions(np.array(points), tuple(corners))

    def __repr__(self) -> str:
        return (
            f"RobotModel(name={self.name!r}, nq={self.nq}, nv={self.nv}, mass={self.mass:.3f} kg, "
            f"contacts={list(self.contact_names)})"
        )


# ---------------------------------------------------------------------- loaders


def _build_pinocchio(model_file: ModelFile) -> pin.Model:
    try:
        if model_file.format is ModelFormat.URDF:
            return pin.buildModelFromUrdf(str(model_file.path), pin.JointModelFreeFlyer())
        return pin.buildModelFromMJCF(str(model_file.path))
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError from C++
        raise ModelError(f"Pinocchio cannot load {model_file.path}: {exc}") from exc


def _read_spec(model_file: ModelFile, pin_model: pin.Model | None) -> mujoco.MjSpec:
    """The model file as an editable MuJoCo spec (URDF joints in the order of
    ``pin_model``, which URDF files need)."""
    if model_file.format is ModelFormat.URDF:
        joint_order = [
            f.name for f in pin_model.frames if f.type in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT)
        ]
        spec = mjspec_from_urdf(
            model_file.path,
            joint_order=joint_order,
            package_dirs=model_file.package_dirs,
            root_body=model_file.root_body,
        ).spec
        if not model_file.keep_collision_meshes:
            mujoco_scene.disable_robot_collisions(spec)
        return spec
    try:
        return mujoco.MjSpec.from_file(str(model_file.path))
    except Exception as exc:  # MuJoCo raises ValueError with the parser message
        raise ModelError(f"MuJoCo cannot read MJCF {model_file.path}: {exc}") from exc


def _scene_edits(
    spec: mujoco.MjSpec, description: RobotDescription, model_file: ModelFile, joint_names: list[str]
) -> mujoco_scene.JointActuation:
    """The edits every scene of the robot gets (contacts, floor, actuators);
    returns what was found of the model's own actuators."""
    # Fused bodies would vanish as frames, and an aligned free body would no longer
    # have Pinocchio's root frame.
    spec.compiler.fusestatic = False
    spec.compiler.alignfree = False
    # Checked before the motors are added so that a mismatch is reported as such,
    # not as a motor on an unknown joint.
    spec_joints = [j.name for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE]
    compare_joint_names(spec_joints, joint_names, path=model_file.path)
    mujoco_scene.add_contact_geoms(spec, description.contacts, friction=description.friction)
    mujoco_scene.ensure_floor(spec, friction=description.friction)
    return mujoco_scene.prepare_actuators(spec, joint_names, replace=description.replace_actuators)


def _finish_mujoco(
    spec: mujoco.MjSpec,
    description: RobotDescription,
    model_file: ModelFile,
    joint_names: list[str],
    *,
    default_limits: dict[str, float],
) -> tuple[mujoco.MjModel, dict[str, float]]:
    """Apply the scene edits to ``spec``, compile it, return it and the torque limits."""
    actuation = _scene_edits(spec, description, model_file, joint_names)
    fallback = {**default_limits, **actuation.model_limits}
    limits = expand_per_joint(
        description.torque_limits,
        joint_names,
        what="torque_limits",
        default=lambda name: fallback.get(name, np.inf),
    )
    mujoco_scene.set_motors(spec, joint_names, limits, existing=actuation.kept)
    try:
        mj_model = spec.compile()
    except Exception as exc:  # MuJoCo raises ValueError with the compiler message
        raise ModelError(f"MuJoCo cannot compile {model_file.path}: {exc}") from exc
    return mj_model, limits


def _load_urdf(description: RobotDescription, model_file: ModelFile) -> _Models:
    parse_urdf(model_file.path)  # a clear ModelError for malformed XML, before Pinocchio's
    pin_model = _build_pinocchio(model_file)
    joint_names = check_pinocchio_floating_base(pin_model, path=model_file.path)
    spec = _read_spec(model_file, pin_model)
    effort = np.asarray(pin_model.effortLimit)
    # URDF <limit effort> is the default torque limit; 0 means "not given".
    urdf_limits = {
        name: float(effort[pin_model.idx_vs[pin_model.getJointId(name)]]) or np.inf for name in joint_names
    }
    mj_model, limits = _finish_mujoco(spec, description, model_file, joint_names, default_limits=urdf_limits)
    check_floating_base_structure(mj_model, pin_model, path=model_file.path)
    return _Models(mj_model, pin_model, joint_names, limits)


def _load_mjcf(description: RobotDescription, model_file: ModelFile) -> _Models:
    spec = _read_spec(model_file, None)  # parse errors before Pinocchio's
    pin_model = _build_pinocchio(model_file)
    joint_names = check_pinocchio_floating_base(pin_model, path=model_file.path)
    mj_model, limits = _finish_mujoco(spec, description, model_file, joint_names, default_limits={})
    check_floating_base_structure(mj_model, pin_model, path=model_file.path)
    return _Models(mj_model, pin_model, joint_names, limits)

