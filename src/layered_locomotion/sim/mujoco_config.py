"""Config of the MuJoCo simulation backend (light: imports no MuJoCo)."""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar, Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat

from layered_locomotion.config.layer import BuildContext, LayerConfig
from layered_locomotion.config.robot import ModelRobot, Vector3
from layered_locomotion.exceptions import ConfigError

if TYPE_CHECKING:
    from layered_locomotion.config.stack import StackConfig


class MujocoSimConfig(LayerConfig):
    """Full rigid-body simulation of a ``robot: {kind: model}`` in MuJoCo.

    One ``mj_step`` per sim period (the MuJoCo timestep is set to it). The
    command's torques are held between controller ticks; when the command has
    joint references and ``joint_pd`` is on, a joint-level PD around them with
    the robot YAML's ``joint_gains`` is added at the sim rate, as motor boards do.

    Attributes:
        joint_pd: apply the joint-level PD around the command's references.
        pd_gain_scale: multiplies the YAML gains.
        initial_base_position: base position at reset [m]; ``None``: the robot's
            nominal configuration (feet on the floor).
        initial_base_rpy: base roll, pitch, yaw at reset [rad].
        fall_on_contact: report ``fallen`` when a non-foot geom touches the ground.
        fall_height_fraction: also report ``fallen`` when the CoM's height above
            the lowest contact point drops below this fraction of its value at
            reset (0 disables). Robots built from URDF keep only their foot
            boxes colliding, so without this a fallen humanoid sinks through
            the floor unnoticed.
        integrator: MuJoCo integrator. The PD's damping is applied as MuJoCo
            joint damping, integrated implicitly by both (see
            ``MujocoSimulator.joint_torques``).
        video_path: write an offscreen MP4 there (skipped with a warning when no
            OpenGL platform or OpenCV is available; see docs/mujoco.md).
        video_fps: frames per second of the video.
    """

    kind: Literal["mujoco"] = "mujoco"
    applies_scenario: ClassVar[frozenset[str]] = frozenset({"com_force", "pushes", "payload", "terrain", "ground"})
    measures_base: ClassVar[bool] = True
    joint_pd: bool = True
    pd_gain_scale: NonNegativeFloat = 1.0
    initial_base_position: Vector3 | None = None
    initial_base_rpy: Vector3 = (0.0, 0.0, 0.0)
    fall_on_contact: bool = True
    fall_height_fraction: float = Field(0.5, ge=0.0, lt=1.0)
    integrator: Literal["euler", "implicitfast"] = "implicitfast"
    video_path: str | None = None
    video_fps: PositiveFloat = 30.0

    def check(self, stack: "StackConfig", *, layer: str) -> None:
        robot = stack.robot
        if not isinstance(robot, ModelRobot):
            raise ConfigError(f"the mujoco simulator needs robot kind 'model', got {robot.kind!r}", path="robot.kind")
        model = robot.robot_model().mj_model
        bodies = [model.body(i).name for i in range(1, model.nbody)]
        named = [(f"scenario.pushes.{i}.body", push.body) for i, push in enumerate(stack.scenario.pushes)]
        if stack.scenario.payload is not None:
            named.append(("scenario.payload.body", stack.scenario.payload.body))
        for path, body in named:
            if body is not None and body not in bodies:
                raise ConfigError(f"no body named {body!r} in robot {robot.name!r}; bodies: {', '.join(bodies)}", path=path)

    def build(self, context: BuildContext):
        from layered_locomotion.sim.mujoco_backend import MujocoSimulator

        return MujocoSimulator(self, context)
