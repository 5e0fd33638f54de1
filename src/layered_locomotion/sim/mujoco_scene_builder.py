"""The simulated world: the robot's MuJoCo spec plus terrain and payload.

:class:`~layered_locomotion.robots.RobotModel` keeps only its compiled
``MjModel``, so the spec is rebuilt here from the same description with the
same edits as the loader (contact geoms, floor, torque motors); the compiled
scene is then checked to have the robot's coordinates and actuators. Terrain
geoms go in a static body ``terrain`` and the payload in a child body
``payload`` of its carrier, so the robot's joints and actuators keep their
indices (body and geom indices may shift: look them up by name).
"""

from __future__ import annotations

import mujoco
import numpy as np

from layered_locomotion.config.scenario import PayloadConfig, TerrainConfig
from layered_locomotion.exceptions import ConfigError, ModelError
from layered_locomotion.terrain import Box
from layered_locomotion.robots import RobotModel

TERRAIN_BODY = "terrain"
PAYLOAD_BODY = "payload"
_TERRAIN_RGBA = (0.55, 0.6, 0.65, 1.0)


def robot_spec(robot: RobotModel) -> mujoco.MjSpec:
    """A fresh, editable spec of ``robot``'s MuJoCo model (robot, floor, motors)."""
    return robot.editable_spec()


def root_body_name(robot: RobotModel) -> str:
    """Name of the free-joint (floating base) body."""
    model = robot.mj_model
    for joint in range(model.njnt):
        if model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_FREE:
            return model.body(int(model.jnt_bodyid[joint])).name
    raise ModelError(f"robot {robot.name!r} has no free joint")  # pragma: no cover - loader checks


def robot_body(spec: mujoco.MjSpec, name: str, *, path: str) -> mujoco.MjsBody:
    """The body ``name`` of the robot, or a :class:`ConfigError` at ``path`` listing the bodies."""
    body = spec.body(name)
    if body is None or name in ("world", TERRAIN_BODY):
        names = sorted(b.name for b in spec.bodies if b.name and b.name not in ("world", TERRAIN_BODY))
        raise ConfigError(f"no body named {name!r} in the robot; bodies: {names}", path=path)
    return body


# ---------------------------------------------------------------------- payload


def add_payload(spec: mujoco.MjSpec, payload: PayloadConfig, *, carrier: str) -> None:
    """Attach a non-colliding box of ``payload.mass`` to body ``carrier``."""
    parent = robot_body(spec, carrier, path="scenario.payload.body")
    mass = payload.mass_at(0.0)
    body = parent.add_body(
        name=PAYLOAD_BODY,
        pos=list(payload.offset),
        mass=mass,
        inertia=[payload_inertia(mass, payload.size)] * 3,
    )
    body.explicitinertial = True
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[payload.size] * 3,
        contype=0,
        conaffinity=0,
        group=1,
        mass=0.0,
        density=0.0,
        rgba=[0.9, 0.3, 0.1, 1.0],
    )


def payload_inertia(mass: float, size: float) -> float:
    """Principal moment of inertia [kg m²] of a solid cube of ``mass`` [kg]
    and half-size ``size`` [m]."""
    side = 2.0 * size
    return mass * (2 * side**2) / 12.0


def set_body_mass(model: mujoco.MjModel, body: int, *, mass: float, inertia: float) -> None:
    """Give compiled ``model``'s ``body`` a new ``mass`` [kg] and principal
    ``inertia`` [kg m²] in place, with the subtree masses of it and its
    ancestors (MuJoCo normalises ``subtree_com`` by them; the compiler, which
    would recompute them, is not run)."""
    change = mass - float(model.body_mass[body])
    model.body_mass[body] = mass
    model.body_inertia[body] = inertia
    ancestor = body
    while ancestor > 0:
        model.body_subtreemass[ancestor] += change
        ancestor = int(model.body_parentid[ancestor])
    model.body_subtreemass[0] += change


# ---------------------------------------------------------------------- terrain


def terrain_body(spec: mujoco.MjSpec) -> mujoco.MjsBody:
    """The static body ``terrain`` that holds the terrain's geoms (created on first use)."""
    body = spec.body(TERRAIN_BODY)
    return body if body is not None else spec.worldbody.add_body(name=TERRAIN_BODY)


def _add_box(body: mujoco.MjsBody, *, name: str = "", center, half_size, friction: float, pitch: float = 0.0) -> None:
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=list(center),
        size=list(half_size),
        rgba=list(_TERRAIN_RGBA),
        friction=[friction, 0.005, 0.0001],
        # A quaternion, not Euler angles: their unit depends on the model's compiler flags.
        quat=[np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0],
        density=0.0,  # static: no mass in the model totals
    )


def add_terrain(spec: mujoco.MjSpec, terrain: TerrainConfig, *, rng: np.random.Generator, friction: float) -> int:
    """Add the terrain's geometry to ``spec`` (static body ``terrain``); return how many geoms."""
    return terrain.build(rng).add_to_scene(spec, friction=friction)


def add_boxes(spec: mujoco.MjSpec, boxes: list[Box], *, friction: float, label: str = "terrain box") -> int:
    """Add terrain boxes to ``spec`` (static body ``terrain``), named
    ``<label> 1``, ``<label> 2``, ... (a fall's cause names them); return how many."""
    if not boxes:
        return 0
    body = terrain_body(spec)
    for index, (centre, half, pitch) in enumerate(boxes, start=1):
        _add_box(body, name=f"{label} {index}", center=centre, half_size=half, friction=friction, pitch=pitch)
    return len(boxes)


def set_ground_friction(spec: mujoco.MjSpec, friction: float) -> None:
    """Make the ground's sliding friction ``friction`` in every contact with it.

    MuJoCo combines two geoms' friction by their maximum unless one has the
    higher ``priority``: the floor and the terrain get priority 1, so their
    friction is the contact's, whatever the robot's geoms have.
    """
    ground = [g for g in spec.worldbody.geoms]
    terrain = spec.body(TERRAIN_BODY)
    if terrain is not None:
        ground += list(terrain.geoms)
    for geom in ground:
        geom.friction = [friction, *geom.friction[1:]]
        geom.priority = 1


def ensure_light(spec: mujoco.MjSpec) -> None:
    """Add a directional light over the scene if the model has none (for video only)."""
    if any(True for _ in spec.lights):
        return
    spec.worldbody.add_light(
        name="scene_light",
        pos=[0.0, 0.0, 5.0],
        dir=[0.0, 0.3, -1.0],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        diffuse=[0.8, 0.8, 0.8],
        castshadow=False,
    )


def compile_scene(spec: mujoco.MjSpec, robot: RobotModel) -> mujoco.MjModel:
    """Compile ``spec`` and check it kept the robot's coordinates and actuators."""
    try:
        model = spec.compile()
    except Exception as exc:  # MuJoCo compiler errors
        raise ModelError(f"MuJoCo cannot compile the scene of {robot.name!r}: {exc}") from exc
    reference = robot.mj_model
    if (model.nq, model.nv, model.nu) != (reference.nq, reference.nv, reference.nu):
        raise ModelError(
            f"scene of {robot.name!r} has nq/nv/nu {(model.nq, model.nv, model.nu)}, the robot "
            f"{(reference.nq, reference.nv, reference.nu)}"
        )
    return model
