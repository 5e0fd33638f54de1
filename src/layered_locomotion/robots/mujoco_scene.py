"""Edits applied to every robot's MuJoCo spec, whatever the source format:
contact collision boxes, friction, a floor, and one torque motor per joint.

None of these change the robot's kinematics or inertia, so the MuJoCo model stays
comparable with the Pinocchio one (added geoms are massless).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from layered_locomotion.exceptions import ModelError
from layered_locomotion.robots.description import ContactDescription

FLOOR_NAME = "floor"

# MuJoCo's default torsional and rolling friction, kept when setting the sliding one.
_SECONDARY_FRICTION = (0.005, 0.0001)


class JointActuation(NamedTuple):
    """Actuators of a spec as seen by the loader."""

    kept: bool
    """The file's own actuators were kept (they are torque motors in joint order)."""
    model_limits: dict[str, float]
    """Torque limit [N m] the file gives each joint (actuator ctrlrange), if any."""


def find_body(spec: mujoco.MjSpec, name: str, *, what: str) -> mujoco.MjsBody:
    """The spec body called ``name``.

    Raises:
        ModelError: no such body; the message lists the valid names.
    """
    body = spec.body(name)
    if body is None:
        names = sorted(b.name for b in spec.bodies if b.name and b.name != "world")
        raise ModelError(f"{what}: no body named {name!r} in the MuJoCo model; bodies: {names}")
    return body


def _robot_geoms(spec: mujoco.MjSpec) -> list[mujoco.MjsGeom]:
    return [g for b in spec.bodies if b.name != "world" for g in b.geoms]


def disable_robot_collisions(spec: mujoco.MjSpec) -> None:
    """Make every robot geom visual-only (group 3 holds the former collision meshes)."""
    for geom in _robot_geoms(spec):
        if geom.contype or geom.conaffinity:
            geom.contype = 0
            geom.conaffinity = 0
            geom.group = 3


def add_contact_geoms(spec: mujoco.MjSpec, contacts: Sequence[ContactDescription], *, friction: float) -> None:
    """Add the contacts' collision boxes and set the sliding friction of their geoms.

    Raises:
        ModelError: unknown contact body or collision geom name.
    """
    sliding = [friction, *_SECONDARY_FRICTION]
    for contact in contacts:
        body = find_body(spec, contact.frame, what=f"contact {contact.name!r}")
        for i, box in enumerate(contact.collision_boxes):
            # mass=0 and density=0: a body without <inertial> takes its inertia from
            # its geoms, and the added boxes must not change the robot's mass.
            body.add_geom(
                name=box.name or f"{contact.name}_box{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=list(box.half_size),
                pos=list(box.pos),
                mass=0.0,
                density=0.0,
                friction=sliding,
                rgba=[0.9, 0.5, 0.1, 1.0],
                group=0,
            )
        for geom in contact_geoms(spec, contact):
            geom.friction = sliding


def contact_geoms(spec: mujoco.MjSpec, contact: ContactDescription) -> list[mujoco.MjsGeom]:
    """The geoms that make ``contact``: the named ``collision_geoms``, or else the
    colliding geoms of the contact body."""
    if contact.collision_geoms is None:
        body = find_body(spec, contact.frame, what=f"contact {contact.name!r}")
        return [g for g in body.geoms if g.contype or g.conaffinity]
    geoms = []
    for name in contact.collision_geoms:
        geom = spec.geom(name)
        if geom is None:
            names = sorted(g.name for g in spec.geoms if g.name)
            raise ModelError(
                f"contact {contact.name!r}: no geom named {name!r} in the MuJoCo model; geoms: {names}"
            )
        geoms.append(geom)
    return geoms


def ensure_floor(spec: mujoco.MjSpec, *, friction: float) -> None:
    """Add an infinite ground plane named ``floor`` unless the model has one; set its friction."""
    floor = spec.geom(FLOOR_NAME)
    if floor is None:
        floor = spec.worldbody.add_geom(
            name=FLOOR_NAME,
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 0.05],
            rgba=[0.8, 0.8, 0.8, 1.0],
        )
    floor.friction = [friction, *_SECONDARY_FRICTION]


def _is_torque_motor(act: mujoco.MjsActuator) -> bool:
    return (
        act.trntype == mujoco.mjtTrn.mjTRN_JOINT
        and act.dyntype == mujoco.mjtDyn.mjDYN_NONE
        and act.gaintype == mujoco.mjtGain.mjGAIN_FIXED
        and act.biastype == mujoco.mjtBias.mjBIAS_NONE
        and float(act.gainprm[0]) * float(act.gear[0]) == 1.0
        and not np.any(np.asarray(act.gear[1:]))
    )


def _actuator_limit(act: mujoco.MjsActuator) -> float | None:
    lo, hi = float(act.ctrlrange[0]), float(act.ctrlrange[1])
    if act.ctrllimited == mujoco.mjtLimited.mjLIMITED_FALSE or lo >= hi:
        return None
    return min(-lo, hi)


def prepare_actuators(spec: mujoco.MjSpec, joint_names: Sequence[str], *, replace: bool) -> JointActuation:
    """Check the file's actuators, or remove them if ``replace`` (or if there are none).

    Kept actuators must be torque motors (``ctrl`` = joint torque [N m]), one per
    joint, in joint order, so that ``data.ctrl`` lines up with ``joint_names``.

    Raises:
        ModelError: actuators that are not torque motors in joint order, and ``replace`` is false.
    """
    actuators = list(spec.actuators)
    if not actuators:
        return JointActuation(kept=False, model_limits={})
    model_limits = {}
    for act in actuators:
        limit = _actuator_limit(act)
        if act.trntype == mujoco.mjtTrn.mjTRN_JOINT and limit is not None:
            model_limits[act.target] = limit
    if replace:
        for act in actuators:
            spec.delete(act)
        return JointActuation(kept=False, model_limits=model_limits)
    targets = [act.target for act in actuators]
    not_motors = [act.name or act.target for act in actuators if not _is_torque_motor(act)]
    if not_motors or targets != list(joint_names):
        raise ModelError(
            "the model's actuators must be torque motors (gear*gain = 1, no dynamics or bias), one "
            f"per joint in joint order {list(joint_names)}; got targets {targets}"
            + (f", not torque motors: {not_motors}" if not_motors else "")
            + ". Set 'replace_actuators: true' in the robot description to use torque motors instead."
        )
    return JointActuation(kept=True, model_limits=model_limits)


def set_motors(
    spec: mujoco.MjSpec,
    joint_names: Sequence[str],
    limits: Mapping[str, float],
    *,
    existing: bool,
) -> None:
    """Give each joint a torque motor with ``ctrlrange = ±limit`` (unlimited for ``inf``).

    With ``existing``, the kept actuators (one per joint, in order) get the limits;
    otherwise motors named after the joints are added.
    """
    if existing:
        motors = list(spec.actuators)
    else:
        motors = [
            spec.add_actuator(
                name=joint,
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                target=joint,
                gear=[1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            )
            for joint in joint_names
        ]
    for motor, joint in zip(motors, joint_names, strict=True):
        limit = limits[joint]
        if np.isfinite(limit):
            motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            motor.ctrlrange = [-limit, limit]
        else:
            motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
