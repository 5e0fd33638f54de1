"""Load-time checks that a MuJoCo and a Pinocchio model describe the same robot.

Run once per load on one pseudo-random state, they catch the silent ways two
importers can disagree (joint order, dropped bodies, offsets such as MJCF
``ref``, armature, inertia derived from geoms) before a controller trusts them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from layered_locomotion.exceptions import ModelError
from layered_locomotion.robots.conventions import FloatingBaseConvention, FloatArray

_POSITION_TOLERANCE = 1e-8  # [m]
_RELATIVE_TOLERANCE = 1e-8  # mass and mass matrix, relative to their largest entry


def check_pinocchio_floating_base(pin_model: pin.Model, *, path: Path) -> list[str]:
    """Check Pinocchio's model is a free-flyer plus 1-DoF joints; return the joint
    names without the free-flyer.

    Raises:
        ModelError: no free-flyer, or joints with several coordinates.
    """
    if pin_model.njoints < 2 or pin_model.joints[1].shortname() != "JointModelFreeFlyer":
        first = pin_model.joints[1].shortname() if pin_model.njoints > 1 else "none"
        raise ModelError(
            f"{path}: the robot has no floating base: Pinocchio's first joint is {first}, expected a "
            "free joint on the root body (MJCF: add <freejoint/> to the root body)"
        )
    pin_names = list(pin_model.names)[2:]
    bad = [n for n, j in zip(pin_names, list(pin_model.joints)[2:]) if j.nq != 1 or j.nv != 1]
    if bad:
        raise ModelError(
            f"{path}: Pinocchio models these joints with more than one coordinate (e.g. URDF "
            f"'continuous' joints), which MuJoCo does not: {bad}"
        )
    return pin_names


def check_floating_base_structure(mj_model: mujoco.MjModel, pin_model: pin.Model, *, path: Path) -> list[str]:
    """Check both models are a free joint on the root body plus 1-DoF joints with the
    same names in the same order; return the joint names (without the free joint).

    Raises:
        ModelError: naming the first difference.
    """
    if mj_model.njnt == 0 or int(mj_model.jnt_type[0]) != int(mujoco.mjtJoint.mjJNT_FREE):
        raise ModelError(f"{path}: the root body must have a free joint (floating base) in MuJoCo")
    if mj_model.body_parentid[mj_model.jnt_bodyid[0]] != 0:
        raise ModelError(f"{path}: MuJoCo's free joint is not on a root body")
    one_dof = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    bad = [mj_model.joint(j).name for j in range(1, mj_model.njnt) if int(mj_model.jnt_type[j]) not in one_dof]
    if bad:
        raise ModelError(f"{path}: only hinge and slide joints are supported besides the free joint; got {bad}")
    mj_names = [mj_model.joint(j).name for j in range(1, mj_model.njnt)]
    compare_joint_names(mj_names, check_pinocchio_floating_base(pin_model, path=path), path=path)
    if (mj_model.nq, mj_model.nv) != (pin_model.nq, pin_model.nv):
        raise ModelError(
            f"{path}: nq/nv differ: MuJoCo {mj_model.nq}/{mj_model.nv}, "
            f"Pinocchio {pin_model.nq}/{pin_model.nv}"
        )
    return mj_names


def compare_joint_names(mj_names: Sequence[str], pin_names: Sequence[str], *, path: Path) -> None:
    """Raise ModelError unless both models list the same joints in the same order."""
    mj_names, pin_names = list(mj_names), list(pin_names)
    if mj_names != pin_names:
        first = next(
            (i for i, (a, b) in enumerate(zip(mj_names, pin_names)) if a != b),
            min(len(mj_names), len(pin_names)),
        )
        raise ModelError(
            f"{path}: MuJoCo and Pinocchio joint orders differ at index {first}:\n"
            f"  MuJoCo:    {mj_names}\n  Pinocchio: {pin_names}"
        )


def random_state(mj_model: mujoco.MjModel, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
    """A MuJoCo ``(qpos, qvel)`` with a random base pose and joints within their limits."""
    qpos = np.empty(mj_model.nq)
    qpos[:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    for j in range(1, mj_model.njnt):
        if mj_model.jnt_limited[j]:
            low, high = mj_model.jnt_range[j]
        elif int(mj_model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE):
            low, high = -np.pi, np.pi
        else:
            low, high = -0.1, 0.1
        qpos[mj_model.jnt_qposadr[j]] = rng.uniform(low, high)
    qvel = rng.normal(size=mj_model.nv)
    return qpos, qvel


def mujoco_mass_matrix(mj_model: mujoco.MjModel, mj_data: mujoco.MjData) -> FloatArray:
    """Dense joint-space inertia matrix of ``mj_data`` (its positions must be forwarded)."""
    dense = np.zeros((mj_model.nv, mj_model.nv))
    mujoco.mj_fullM(mj_model, mj_data, dense)
    return dense


def pinocchio_mass_matrix(pin_model: pin.Model, pin_data: pin.Data, q: FloatArray) -> FloatArray:
    """Dense joint-space inertia matrix (CRBA fills only the upper triangle)."""
    upper = np.triu(pin.crba(pin_model, pin_data, q))
    return upper + np.triu(upper, 1).T


def check_same_dynamics(
    mj_model: mujoco.MjModel,
    pin_model: pin.Model,
    convention: FloatingBaseConvention,
    *,
    path: Path,
) -> None:
    """Compare total mass, every common body position and the mass matrix at one state.

    Raises:
        ModelError: naming what differs and by how much.
    """
    mj_mass = float(np.sum(mj_model.body_mass))
    pin_mass = float(sum(inertia.mass for inertia in pin_model.inertias))
    if abs(mj_mass - pin_mass) > _RELATIVE_TOLERANCE * max(1.0, mj_mass):
        raise ModelError(f"{path}: total mass differs: MuJoCo {mj_mass} kg, Pinocchio {pin_mass} kg")

    mj_data = mujoco.MjData(mj_model)
    pin_data = pin_model.createData()
    qpos, qvel = random_state(mj_model, np.random.default_rng(20240607))
    mj_data.qpos[:] = qpos
    mj_data.qvel[:] = qvel
    mujoco.mj_forward(mj_model, mj_data)
    q, _ = convention.mujoco_to_pinocchio(qpos, qvel)
    pin.framesForwardKinematics(pin_model, pin_data, q)

    worst_name, worst_error = "", 0.0
    for body in range(1, mj_model.nbody):
        name = mj_model.body(body).name
        if not name or not pin_model.existFrame(name, pin.FrameType.BODY):
            continue
        frame = pin_model.getFrameId(name, pin.FrameType.BODY)
        error = float(np.linalg.norm(pin_data.oMf[frame].translation - mj_data.xpos[body]))
        if error > worst_error:
            worst_name, worst_error = name, error
    if worst_error > _POSITION_TOLERANCE:
        raise ModelError(
            f"{path}: MuJoCo and Pinocchio kinematics differ: body {worst_name!r} is "
            f"{worst_error:.3g} m apart at the same state"
        )

    transform = convention.velocity_map(qpos)
    mj_matrix = mujoco_mass_matrix(mj_model, mj_data)
    pin_matrix = transform.T @ pinocchio_mass_matrix(pin_model, pin_data, q) @ transform
    difference = np.abs(mj_matrix - pin_matrix)
    if difference.max() > _RELATIVE_TOLERANCE * max(1.0, np.abs(mj_matrix).max()):
        row, col = np.unravel_index(int(np.argmax(difference)), difference.shape)
        raise ModelError(
            f"{path}: MuJoCo and Pinocchio mass matrices differ by {difference.max():.3g} at "
            f"({row}, {col}) (check armature and inertias)"
        )

