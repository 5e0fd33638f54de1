"""Disturbances applied by the simulation backend (unknown to the controllers)."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt

from layered_locomotion.config.layer import StrictModel
from layered_locomotion.config.robot import Vector3


class PushConfig(StrictModel):
    """A force pulse on one body (applied at the body's CoM, world axes).

    Attributes:
        force: force [N], world frame.
        start_s: time the push starts [s].
        duration_s: how long it lasts [s] (active on ``[start, start + duration)``).
        body: MuJoCo body name; ``None`` is the floating base (the free-joint body).
    """

    force: Vector3
    start_s: NonNegativeFloat
    duration_s: PositiveFloat
    body: str | None = None


class PayloadConfig(StrictModel):
    """A point-like mass rigidly attached to a body, unknown to the controllers.

    Attributes:
        mass: payload mass [kg].
        offset: payload CoM in the body frame [m].
        body: MuJoCo body name; ``None`` is the floating base.
        size: half-size of the payload box [m] (sets its inertia; it never collides).
    """

    mass: PositiveFloat
    offset: Vector3 = (0.0, 0.0, 0.0)
    body: str | None = None
    size: PositiveFloat = 0.05


class FlatTerrain(StrictModel):
    """The robot model's floor plane only."""

    kind: Literal["flat"] = "flat"


class PyramidStairsTerrain(StrictModel):
    """Square steps rising towards a flat top (a pyramid), centred at ``center``.

    Attributes:
        rise: step height [m].
        go: step depth [m].
        levels: number of steps.
        top_size: side of the top platform [m].
        center: pyramid centre on the floor (x, y) [m].
    """

    kind: Literal["pyramid_stairs"] = "pyramid_stairs"
    rise: PositiveFloat = 0.05
    go: PositiveFloat = 0.3
    levels: PositiveInt = 4
    top_size: PositiveFloat = 1.0
    center: tuple[float, float] = (2.5, 0.0)


class RandomBoxesTerrain(StrictModel):
    """Boxes of random size and height scattered on the floor.

    Attributes:
        count: number of boxes.
        region: half extents (x, y) of the square region around the origin [m].
        size_range: range of box sides [m].
        height_range: range of box heights [m].
        clear_radius: no box within this distance of the origin [m] (the start).
        seed: generator seed; ``None`` draws one from the run's generator.
    """

    kind: Literal["random_boxes"] = "random_boxes"
    count: NonNegativeInt = 40
    region: tuple[PositiveFloat, PositiveFloat] = (4.0, 4.0)
    size_range: tuple[PositiveFloat, PositiveFloat] = (0.2, 0.5)
    height_range: tuple[NonNegativeFloat, NonNegativeFloat] = (0.01, 0.05)
    clear_radius: NonNegativeFloat = 0.6
    seed: int | None = None


class SlopeTerrain(StrictModel):
    """An inclined plane rising along +x from ``start_x``.

    Attributes:
        angle_deg: inclination [deg].
        start_x: where the slope leaves the floor [m].
        length: horizontal length of the slope [m].
        width: its width along y [m].
    """

    kind: Literal["slope"] = "slope"
    angle_deg: float = Field(10.0, gt=-45.0, lt=45.0)
    start_x: float = 1.0
    length: PositiveFloat = 4.0
    width: PositiveFloat = 4.0


TerrainConfig = Annotated[
    Union[FlatTerrain, PyramidStairsTerrain, RandomBoxesTerrain, SlopeTerrain], Field(discriminator="kind")
]


class ScenarioConfig(StrictModel):
    """What the world does to the robot.

    Attributes:
        com_force: constant force on the CoM [N], world frame, unknown to the controllers.
        com_force_start_s: time the force is switched on [s].
        pushes: force pulses on bodies (full-body simulators).
        payload: an unmodelled mass attached to the robot (full-body simulators).
        terrain: the ground (full-body simulators).
    """

    com_force: Vector3 = (0.0, 0.0, 0.0)
    com_force_start_s: NonNegativeFloat = 0.0
    pushes: list[PushConfig] = Field(default_factory=list)
    payload: PayloadConfig | None = None
    terrain: TerrainConfig = Field(default_factory=FlatTerrain)
