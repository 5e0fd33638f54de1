"""Messages exchanged between layers.

All messages are frozen dataclasses holding NumPy arrays in SI units, expressed
in the inertial (world) frame unless a docstring says otherwise. Each message
that a layer produces carries the scheduler ``tick`` it was produced at, so a
consumer can tell how old it is.
"""

from __future__ import annotations

import bisect
import copyreg
import functools
import math
from abc import ABC, abstractmethod
from fractions import Fraction
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, NamedTuple, Sequence

import numpy as np

from layered_locomotion.exceptions import InfeasibleRequestError

GRAVITY = np.array([0.0, 0.0, -9.81])
"""Gravity acceleration in the world frame [m/s^2]."""


def _mapping_proxy(items: dict) -> MappingProxyType:
    return MappingProxyType(items)


def _reduce_mapping_proxy(proxy: MappingProxyType) -> tuple:
    # By a module-level function: the type itself has no importable name.
    return _mapping_proxy, (dict(proxy),)


# Messages hold read-only mappings; pickle refuses MappingProxyType, and messages
# must cross to a worker process (``schedule.parallel``).
copyreg.pickle(MappingProxyType, _reduce_mapping_proxy)


def _frozen_array(value: object, *, shape: tuple[int, ...] | None = None) -> np.ndarray:
    array = np.array(value, dtype=float)
    if shape is not None and array.shape != shape:
        raise ValueError(f"expected shape {shape}, got {array.shape}")
    array.setflags(write=False)
    return array


# --------------------------------------------------------------------------- knots


def whole_knots(elapsed_s: float | Fraction, knot_dt: float) -> int:
    """Whole knots of ``knot_dt`` [s] in ``elapsed_s`` [s], floored exactly
    (floats are read as their shortest decimal, never rounded)."""
    elapsed = elapsed_s if isinstance(elapsed_s, Fraction) else Fraction(str(elapsed_s))
    return math.floor(elapsed / Fraction(str(knot_dt)))


@functools.lru_cache(maxsize=64)
def _knots_per_tick(base_dt: float, knot_dt: float) -> Fraction:
    """``base_dt / knot_dt`` exactly (read as decimals); cached: called every tick."""
    return Fraction(str(base_dt)) / Fraction(str(knot_dt))


def shift_knots(array: np.ndarray, knots: int, *, axis: int = 0) -> np.ndarray:
    """``array`` advanced by ``knots`` along ``axis``, the last knot repeated."""
    if knots <= 0:
        return array
    count = array.shape[axis]
    return np.take(array, np.minimum(np.arange(count) + knots, count - 1), axis=axis)


# --------------------------------------------------------------------------- contacts


@dataclass(frozen=True)
class ContactPhase:
    """One planned placement of a contact (a foot) on the ground.

    Attributes:
        start_time: time the contact is made [s].
        end_time: time the contact is broken [s] (``inf`` for the last phase).
        position: contact frame origin in the world [m], shape (3,).
        rotation: contact frame orientation in the world, shape (3, 3).
    """

    start_time: float
    end_time: float
    position: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _frozen_array(self.position, shape=(3,)))
        object.__setattr__(self, "rotation", _frozen_array(self.rotation, shape=(3, 3)))
        if not self.end_time > self.start_time:
            raise InfeasibleRequestError(
                f"contact phase ends ({self.end_time} s) before it starts ({self.start_time} s)"
            )

    def is_active(self, time: float) -> bool:
        """Whether the contact is on the ground at ``time`` [s] (closed-open interval)."""
        return self.start_time <= time < self.end_time


@dataclass(frozen=True)
class ContactPlan:
    """The contact sequence: for each named contact, its phases in time order.

    Attributes:
        phases: contact name -> ordered, non-overlapping :class:`ContactPhase` tuple.
        corners: contact name -> corner positions in the contact frame [m], shape (n, 3).
    """

    phases: Mapping[str, tuple[ContactPhase, ...]]
    corners: Mapping[str, np.ndarray]

    def __post_init__(self) -> None:
        if set(self.phases) != set(self.corners):
            raise InfeasibleRequestError(
                f"contact plan names {sorted(self.phases)} differ from corner names "
                f"{sorted(self.corners)}"
            )
        for name, phases in self.phases.items():
            for before, after in zip(phases, phases[1:]):
                if after.start_time < before.end_time:
                    raise InfeasibleRequestError(
                        f"contact {name!r}: phase starting at {after.start_time} s overlaps "
                        f"the previous one ending at {before.end_time} s"
                    )
        object.__setattr__(self, "phases", MappingProxyType(dict(self.phases)))
        object.__setattr__(
            self,
            "corners",
            MappingProxyType({k: _frozen_array(v) for k, v in self.corners.items()}),
        )
        object.__setattr__(
            self, "_starts", {k: [p.start_time for p in v] for k, v in self.phases.items()}
        )

    @property
    def contact_names(self) -> tuple[str, ...]:
        return tuple(self.phases)

    def _index_at_or_before(self, name: str, time: float) -> int:
        return bisect.bisect_right(self._starts[name], time) - 1  # type: ignore[attr-defined]

    def active_phase(self, name: str, time: float) -> ContactPhase | None:
        """The phase of contact ``name`` that is active at ``time`` [s], or ``None``."""
        index = self._index_at_or_before(name, time)
        if index >= 0 and self.phases[name][index].is_active(time):
            return self.phases[name][index]
        return None

    def is_active(self, name: str, time: float) -> bool:
        return self.active_phase(name, time) is not None

    def current_or_next_phase(self, name: str, time: float) -> ContactPhase:
        """The phase active at ``time``, else the next one, else the last one.

        This is the nominal placement the contact is heading to (or standing on).
        """
        phases = self.phases[name]
        index = self._index_at_or_before(name, time)
        if index >= 0 and phases[index].is_active(time):
            return phases[index]
        return phases[min(index + 1, len(phases) - 1)]

    def phase_indices(self, name: str, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sample contact ``name`` at many times [s] at once.

        Returns the index in ``phases[name]`` of the phase
        :meth:`current_or_next_phase` gives at each time, and whether that
        phase is active then (:meth:`is_active`)."""
        starts, ends, _, _ = self._arrays(name)
        times = np.asarray(times, float)
        before = np.searchsorted(starts, times, side="right") - 1
        clipped = np.maximum(before, 0)
        active = (before >= 0) & (times < ends[clipped])
        chosen = np.where(active, before, np.minimum(before + 1, len(starts) - 1))
        return chosen, active

    def placement_arrays(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Positions (P, 3) [m] and rotations (P, 3, 3) of contact ``name``'s
        phases, stacked."""
        return self._arrays(name)[2:]

    def _arrays(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # Start and end times, positions and rotations of a contact's phases as
        # arrays, built on first use and kept (the plan is frozen).
        cache = self.__dict__.setdefault("_array_cache", {})
        if name not in cache:
            phases = self.phases[name]
            cache[name] = tuple(_frozen_array(values) for values in (
                [p.start_time for p in phases], [p.end_time for p in phases],
                [p.position for p in phases], [p.rotation for p in phases],
            ))
        return cache[name]

    def end_time(self) -> float:
        """Time of the last contact change [s] (start of the final phases)."""
        return max(p[-1].start_time for p in self.phases.values())


# --------------------------------------------------------------------------- states


@dataclass(frozen=True)
class CentroidalState:
    """Centroidal state of the robot.

    Attributes:
        com_position: centre of mass in the world [m], shape (3,).
        linear_momentum: total linear momentum [kg m/s], shape (3,).
        angular_momentum: total angular momentum about the CoM, world axes
            [kg m^2/s], shape (3,).
    """

    com_position: np.ndarray
    linear_momentum: np.ndarray
    angular_momentum: np.ndarray

    def __post_init__(self) -> None:
        for name in ("com_position", "linear_momentum", "angular_momentum"):
            object.__setattr__(self, name, _frozen_array(getattr(self, name), shape=(3,)))


class FallCause(NamedTuple):
    """What ended a run as a fall.

    Attributes:
        time: simulated time of the measurement that reported the fall [s].
        kind: ``"contact"`` (a robot geom that may not touch the ground did),
            ``"sunk"`` (the CoM came down towards the feet) or ``"non_finite"``.
        bodies: for a contact, the robot's body and the ground's geom (or its
            body when unnamed), e.g. ``("RL_calf", "step 3")``; else ``None``.
    """

    time: float
    kind: str
    bodies: tuple[str, str] | None = None


@dataclass(frozen=True)
class RobotState:
    """What a simulation backend measures.

    Attributes:
        tick: scheduler tick of the measurement.
        time: ``tick * base_dt`` [s].
        mass: total mass [kg].
        centroidal: centroidal state.
        contact_positions: contact name -> contact frame origin in the world [m].
        contact_rotations: contact name -> contact frame orientation, (3, 3).
        contacts_active: contact name -> whether the contact touches the ground.
        qpos, qvel: full generalised coordinates in the simulator's convention
            (``None`` for the reduced centroidal simulator).
        fallen: a non-foot body touched the ground.
        contact_forces: contact name -> total force the ground exerts on the
            contact [N], world frame, when the backend measures it.
        fall_cause: what made ``fallen`` true, when the backend says.
    """

    tick: int
    time: float
    mass: float
    centroidal: CentroidalState
    contact_positions: Mapping[str, np.ndarray]
    contact_rotations: Mapping[str, np.ndarray]
    contacts_active: Mapping[str, bool]
    qpos: np.ndarray | None = None
    qvel: np.ndarray | None = None
    fallen: bool = False
    contact_forces: Mapping[str, np.ndarray] | None = None
    fall_cause: FallCause | None = None

    @property
    def com_velocity(self) -> np.ndarray:
        """CoM velocity [m/s]."""
        return self.centroidal.linear_momentum / self.mass


# --------------------------------------------------------------------------- references


@dataclass(frozen=True)
class CentroidalReference:
    """The CoM reference sampled at given times.

    Attributes:
        times: sample times [s], shape (n,).
        com_position: [m], shape (n, 3).
        com_velocity: [m/s], shape (n, 3).
        com_acceleration: [m/s^2], shape (n, 3).
        angular_momentum: reference angular momentum about the CoM [kg m^2/s], (n, 3).
    """

    times: np.ndarray
    com_position: np.ndarray
    com_velocity: np.ndarray
    com_acceleration: np.ndarray
    angular_momentum: np.ndarray

    def __post_init__(self) -> None:
        n = len(np.atleast_1d(self.times))
        object.__setattr__(self, "times", _frozen_array(np.atleast_1d(self.times)))
        for name in ("com_position", "com_velocity", "com_acceleration", "angular_momentum"):
            object.__setattr__(self, name, _frozen_array(getattr(self, name), shape=(n, 3)))


class ComTrajectory(ABC):
    """A CoM reference that can be sampled at any time (planner output), with
    the base heading, yaw rate and pitch the plan asks for.

    Subclasses implement :meth:`sample`; those that plan a heading override
    :meth:`heading_at` (and, when they know it in closed form,
    :meth:`yaw_rate_at`), those that plan a base pitch :meth:`pitch_at`.
    Times outside the planned span are clamped to its ends (zero velocity and
    acceleration beyond them).
    """

    YAW_RATE_STEP = 1e-3
    """Half-width [s] of the central difference :meth:`yaw_rate_at` takes by default."""

    @abstractmethod
    def sample(self, times: Sequence[float] | np.ndarray) -> CentroidalReference:
        """The reference at ``times`` [s]."""

    def heading_at(self, time: float) -> float | None:
        """Planned base heading (yaw) at ``time`` [rad], or ``None`` when the
        trajectory plans none: a controller then holds the heading the robot
        started with."""
        return None

    def yaw_rate_at(self, time: float) -> float:
        """Planned yaw rate at ``time`` [rad/s]: the central difference of
        :meth:`heading_at` over ± :attr:`YAW_RATE_STEP`; 0 without a heading."""
        if self.heading_at(time) is None:
            return 0.0
        step = self.YAW_RATE_STEP
        return (float(self.heading_at(time + step)) - float(self.heading_at(time - step))) / (2 * step)

    def pitch_at(self, time: float) -> float:
        """Planned base pitch at ``time`` [rad] (positive: nose down, about the
        heading's lateral axis); 0: level."""
        return 0.0


class SwingSample(NamedTuple):
    """A foot's reference at one time (world frame).

    Attributes:
        position: [m], (3,). velocity: [m/s], (3,). acceleration: [m/s²], (3,).
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class FootTrajectory(ABC):
    """The path of one swinging contact from lift-off to touchdown (planner output).

    Attributes:
        start_time, end_time: lift-off and touchdown times [s].
    """

    start_time: float
    end_time: float

    @abstractmethod
    def sample(self, time: float) -> SwingSample:
        """Position, velocity and acceleration at ``time`` [s]."""

    def __call__(self, time: float) -> SwingSample:
        """Same as :meth:`sample`."""
        return self.sample(time)


@dataclass(frozen=True)
class PlannerOutput:
    """What the trajectory planner produces.

    Attributes:
        tick: tick at which it was produced.
        contact_plan: the contact sequence with nominal footholds.
        com_trajectory: the CoM reference (position, velocity, acceleration)
            and the base heading, yaw rate and pitch.
        swing_trajectories: contact name -> :class:`FootTrajectory` of each
            contact swinging at ``tick``; empty when the planner plans none
            (whole-body controllers then give swinging feet no target).
    """

    tick: int
    contact_plan: ContactPlan
    com_trajectory: ComTrajectory
    swing_trajectories: Mapping[str, FootTrajectory] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.com_trajectory, ComTrajectory):
            raise InfeasibleRequestError(
                f"com_trajectory is a {type(self.com_trajectory).__name__}, not a ComTrajectory"
            )
        swings = dict(self.swing_trajectories)
        for name, swing in swings.items():
            if not isinstance(swing, FootTrajectory):
                raise InfeasibleRequestError(
                    f"swing trajectory of contact {name!r} is a {type(swing).__name__}, not a FootTrajectory"
                )
        object.__setattr__(self, "swing_trajectories", MappingProxyType(swings))


# --------------------------------------------------------------------------- MPC


@dataclass(frozen=True)
class SolverStats:
    """How one solve went.

    Attributes:
        success: the solve converged: the solver reports convergence *and*
            every constraint holds to ``tolerance``. A real-time iteration
            that stops at its iteration budget is not a success (status
            ``iteration_budget``), even when its iterate is applied.
        status: the solver's return status (``converged``,
            ``iteration_budget``, IPOPT's ``Solve_Succeeded``, a failure...).
        iterations: iterations used.
        solve_time_s: wall-clock time of the solve [s] (logged only, never fed back).
        cost: cost at the returned point.
        violations: constraint family -> largest violation at the returned
            point, in problem units (m, m/s, per unit mass; e.g.
            ``dynamics``, ``friction_cone``, ``contact_box``,
            ``lyapunov_decrease``, ``angular_momentum``).
        tolerance: the feasibility tolerance ``success`` was judged with.
    """

    success: bool
    status: str
    iterations: int
    solve_time_s: float
    cost: float = float("nan")
    violations: Mapping[str, float] = field(default_factory=dict)
    tolerance: float = float("nan")

    @property
    def max_violation(self) -> float:
        """Largest violation over all families (0 when none is reported)."""
        return max(self.violations.values(), default=0.0)


@dataclass(frozen=True)
class MpcSolution:
    """Output of a centroidal MPC.

    Attributes:
        tick: tick of the measurement the MPC solved from.
        knot_dt: time between prediction knots [s].
        corner_forces: contact name -> forces at each corner over the horizon [N],
            shape (N, n_corners, 3). Index 0 is the force to apply now.
        contact_positions: contact name -> predicted contact frame origin [m],
            shape (N + 1, 3).
        footholds: contact name -> adjusted position of the contact's current or
            next placement [m], shape (3,).
        com_position: predicted CoM [m], shape (N + 1, 3).
        com_velocity: predicted CoM velocity [m/s], shape (N + 1, 3).
        angular_momentum: predicted angular momentum [kg m^2/s], shape (N + 1, 3).
        stats: solver statistics.
        fallback: the solution is the fallback (shifted previous solution)
            because the solver failed.
        diagnostics: variant-specific scalars (e.g. adaptation estimate); never
            needed by consumers for control.
    """

    tick: int
    knot_dt: float
    corner_forces: Mapping[str, np.ndarray]
    contact_positions: Mapping[str, np.ndarray]
    footholds: Mapping[str, np.ndarray]
    com_position: np.ndarray
    com_velocity: np.ndarray
    angular_momentum: np.ndarray
    stats: SolverStats
    fallback: bool = False
    diagnostics: Mapping[str, object] = field(default_factory=dict)

    @property
    def horizon(self) -> int:
        """Number of force knots N."""
        return next(iter(self.corner_forces.values())).shape[0]

    def knot_in_effect(self, *, tick: int, base_dt: float) -> int:
        """Index of the knot whose force applies at ``tick``: the whole knots
        elapsed since the solution's tick (computed exactly), capped at the last.

        Args:
            tick: current scheduler tick.
            base_dt: scheduler base period [s].
        """
        ratio = _knots_per_tick(base_dt, self.knot_dt)
        index = ((tick - self.tick) * ratio.numerator) // ratio.denominator
        return min(max(index, 0), self.horizon - 1)

    def total_force(self, knot: int = 0) -> np.ndarray:
        """Sum of all corner forces at ``knot`` [N]."""
        return sum((f[knot].sum(axis=0) for f in self.corner_forces.values()), np.zeros(3))


# --------------------------------------------------------------------------- WBC


@dataclass(frozen=True)
class WbcCommand:
    """Output of a whole-body controller, consumed by the simulation backend.

    Attributes:
        tick: tick at which it was produced.
        joint_torques: actuated joint torques [N m], or ``None``.
        joint_positions: joint position references [rad] for a joint-level PD, or ``None``.
        joint_velocities: joint velocity references [rad/s], or ``None``.
        corner_forces: contact name -> corner forces [N], (n_corners, 3): used by
            the reduced centroidal simulator, which has no joints.
        footholds: contact name -> where the contact is placed when it next lands [m].
        contacts_active: contact name -> whether the contact is commanded in stance.
    """

    tick: int
    joint_torques: np.ndarray | None = None
    joint_positions: np.ndarray | None = None
    joint_velocities: np.ndarray | None = None
    corner_forces: Mapping[str, np.ndarray] | None = None
    footholds: Mapping[str, np.ndarray] | None = None
    contacts_active: Mapping[str, bool] | None = None
