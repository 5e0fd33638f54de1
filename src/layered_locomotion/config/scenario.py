"""Disturbances applied by the simulation backend (unknown to the controllers).

Terrain kinds are plugins (entry-point group ``layered_locomotion.terrain``,
:mod:`~layered_locomotion.registry`): ``scenario.terrain`` is a mapping whose
``kind`` names one, validated by its :class:`TerrainConfig` subclass.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import (
    Field,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    SerializeAsAny,
    field_validator,
    model_validator,
)

from layered_locomotion.config.layer import StrictModel
from layered_locomotion.config.robot import Vector3

if TYPE_CHECKING:
    from layered_locomotion.terrain import Terrain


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

    def is_active(self, time: float) -> bool:
        """Whether the push acts at ``time`` [s]."""
        # A nanosecond of tolerance: times are tick * dt, not exact decimals.
        return self.start_s - 1e-9 <= time < self.start_s + self.duration_s - 1e-9


class PayloadGrowthConfig(StrictModel):
    """A payload's mass rising linearly over a time window (plates put into
    a carried box, as in the paper's §IV-B).

    Attributes:
        final_mass: mass at the end of the window and after it [kg]; more
            than the payload's ``mass`` (the mass until ``start_s``).
        start_s: time the mass starts to grow [s].
        duration_s: how long it grows [s].
    """

    final_mass: PositiveFloat
    start_s: NonNegativeFloat = 0.0
    duration_s: PositiveFloat = 1.0


class PayloadConfig(StrictModel):
    """A point-like mass rigidly attached to a body, unknown to the controllers.

    Attributes:
        mass: payload mass [kg] (the initial one, with ``growth``).
        offset: payload CoM in the body frame [m].
        body: MuJoCo body name; ``None`` is the floating base.
        size: half-size of the payload box [m] (sets its inertia; it never collides).
        growth: the mass grows to ``growth.final_mass`` over a window
            (:meth:`mass_at`); ``None``: constant.
    """

    mass: PositiveFloat
    offset: Vector3 = (0.0, 0.0, 0.0)
    body: str | None = None
    size: PositiveFloat = 0.05
    growth: PayloadGrowthConfig | None = None

    @model_validator(mode="after")
    def _growth_grows(self) -> "PayloadConfig":
        if self.growth is not None and not self.growth.final_mass > self.mass:
            raise ValueError(
                f"growth.final_mass ({self.growth.final_mass:g} kg) must exceed the payload's mass "
                f"({self.mass:g} kg), the mass it grows from"
            )
        return self

    def mass_at(self, time: float) -> float:
        """The payload's mass at ``time`` [s] [kg]."""
        growth = self.growth
        if growth is None:
            return self.mass
        fraction = min(max((time - growth.start_s) / growth.duration_s, 0.0), 1.0)
        return self.mass + fraction * (growth.final_mass - self.mass)

    @property
    def max_mass(self) -> float:
        """The largest mass over a run [kg]."""
        return self.growth.final_mass if self.growth is not None else self.mass


class TerrainConfig(StrictModel):
    """Base class of a terrain kind's light config (no MuJoCo import).

    Subclasses declare ``kind: Literal["name"] = "name"`` and their options,
    and implement :meth:`build`, importing the geometry code inside it.
    """

    kind: str

    @abstractmethod
    def build(self, rng: np.random.Generator) -> "Terrain":
        """The terrain's geometry (:class:`~layered_locomotion.terrain.Terrain`);
        ``rng``: from :meth:`generator`, the only source of its randomness."""

    def generator(self, rng: np.random.Generator) -> np.random.Generator:
        """The generator :meth:`build` draws from, given the run's: the run's
        own by default (a deterministic terrain draws nothing)."""
        return rng

    @property
    def known_to_planner(self) -> bool:
        """Whether planners may know the geometry (default True)."""
        return True


class FlatTerrain(TerrainConfig):
    """The robot model's floor plane only."""

    kind: Literal["flat"] = "flat"

    def build(self, rng: np.random.Generator) -> "Terrain":
        from layered_locomotion.terrain import BoxTerrain

        return BoxTerrain([])


class PyramidStairsTerrain(TerrainConfig):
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

    def build(self, rng: np.random.Generator) -> "Terrain":
        from layered_locomotion.terrain import BoxTerrain, pyramid_stairs_boxes

        return BoxTerrain(pyramid_stairs_boxes(self), label="step")  # step 1 is the lowest


class RandomBoxesTerrain(TerrainConfig):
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

    def build(self, rng: np.random.Generator) -> "Terrain":
        from layered_locomotion.terrain import BoxTerrain, random_boxes

        return BoxTerrain(random_boxes(self, rng))

    def generator(self, rng: np.random.Generator) -> np.random.Generator:
        """One seeded by ``seed``, else by a draw from the run's generator."""
        seed = self.seed
        if seed is None:
            seed = int(rng.integers(0, 2**31 - 1))
        return np.random.default_rng(seed)

    @property
    def known_to_planner(self) -> bool:
        """Only with a ``seed`` (else the boxes come from the run's generator)."""
        return self.seed is not None


class SlopeTerrain(TerrainConfig):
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

    def build(self, rng: np.random.Generator) -> "Terrain":
        from layered_locomotion.terrain import BoxTerrain, slope_boxes

        return BoxTerrain(slope_boxes(self))


class GroundConfig(StrictModel):
    """Properties of the ground (floor and terrain) in the simulator.

    Attributes:
        friction: sliding friction coefficient of the ground; ``None``: the robot
            description's ``friction``. It is the world's, not the controllers'
            assumed μ (that stays the robot description's, or ``mpc.friction``).
    """

    friction: PositiveFloat | None = None


class MeasurementNoiseConfig(StrictModel):
    """Standard deviations of Gaussian noise added to what the controllers
    measure (the simulator's state and the recorded log stay exact).

    Attributes:
        com_position: on the CoM position [m] (and the base position).
        com_velocity: on the CoM velocity [m/s] (linear momentum / mass, and the base velocity).
        angular_momentum: on the angular momentum per unit mass [m²/s].
        joint_position: on the joint angles [rad].
        joint_velocity: on the joint velocities [rad/s].
    """

    com_position: NonNegativeFloat = 0.0
    com_velocity: NonNegativeFloat = 0.0
    angular_momentum: NonNegativeFloat = 0.0
    joint_position: NonNegativeFloat = 0.0
    joint_velocity: NonNegativeFloat = 0.0


class FaultsConfig(StrictModel):
    """Faults injected by the scheduler, drawn from a generator seeded by
    ``schedule.seed`` (a stream of its own: adding faults leaves the terrain and
    the layers' draws unchanged).

    Attributes:
        mpc_failure_probability: chance that an MPC call fails; the loop then
            applies the solver-failure fallback (keeps the held solution) and
            counts it in ``fallbacks.mpc``.
        wbc_failure_probability: the same for the whole-body controller
            (the held command stays applied).
        mpc_latency_ticks: extra ticks before an MPC solution is used, on top
            of ``schedule.delay_ticks.mpc``.
        measurement_nan_probability: chance per sim step that the measured state
            is NaN; layers then get the last finite measurement (counted in
            ``held_measurements``).
        measurement_noise: noise on the measured state.
    """

    mpc_failure_probability: float = Field(0.0, ge=0.0, le=1.0)
    wbc_failure_probability: float = Field(0.0, ge=0.0, le=1.0)
    mpc_latency_ticks: NonNegativeInt = 0
    measurement_nan_probability: float = Field(0.0, ge=0.0, le=1.0)
    measurement_noise: MeasurementNoiseConfig = Field(default_factory=MeasurementNoiseConfig)

    @property
    def noisy(self) -> bool:
        return any(value > 0.0 for value in self.measurement_noise.model_dump().values())


class ScenarioConfig(StrictModel):
    """What the world does to the robot.

    Attributes:
        com_force: constant force on the CoM [N], world frame, unknown to the controllers.
        com_force_start_s: time the force is switched on [s].
        pushes: force pulses on bodies (the reduced simulator applies them to
            the CoM, so their ``body`` must be ``None`` there).
        payload: an unmodelled mass attached to the robot (full-body simulators).
        terrain: the ground (full-body simulators): a mapping whose ``kind``
            names an installed terrain kind.
        ground: ground properties (full-body simulators).
        faults: failures, latency and measurement corruption injected by the scheduler.

    A simulator that does not apply an entry that is set refuses the config
    (``LayerConfig.applies_scenario``).
    """

    com_force: Vector3 = (0.0, 0.0, 0.0)
    com_force_start_s: NonNegativeFloat = 0.0
    pushes: list[PushConfig] = Field(default_factory=list)
    payload: PayloadConfig | None = None
    terrain: SerializeAsAny[TerrainConfig] = Field(default_factory=FlatTerrain)
    ground: GroundConfig = Field(default_factory=GroundConfig)
    faults: FaultsConfig = Field(default_factory=FaultsConfig)

    @field_validator("terrain", mode="before")
    @classmethod
    def _resolve_terrain(cls, value: Any) -> Any:
        from layered_locomotion.registry import resolve_kind

        return resolve_kind("terrain", value)

    def entries_set(self) -> list[str]:
        """The simulator-applied entries that differ from "nothing happens"."""
        entries = []
        if any(self.com_force):
            entries.append("com_force")
        if self.pushes:
            entries.append("pushes")
        if self.payload is not None:
            entries.append("payload")
        if self.terrain.kind != "flat":
            entries.append("terrain")
        if self.ground.friction is not None:
            entries.append("ground")
        return entries
