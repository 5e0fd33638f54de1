"""The Table I grid: its cells, its trials and what each trial's seed draws.

Cells: unmodelled payload on the trunk (0, 10, 15 kg) × terrain (flat, a
pyramid of stairs) × MPC variant (nominal, stable); 50 trials per cell in the
paper. Each trial draws, from its own seed:

* a command: forward speed ~ U[0.1, 0.3) m/s, yaw rate ~ U[-0.2, 0.2) rad/s;
* stairs: rise ~ U[0.05, 0.10) m, go ~ U[0.5, 1.0) m (drawn for flat trials too,
  unused, so the draw order never depends on the terrain).

The trial seed comes from the campaign seed and (payload, terrain, trial
index) only — not from the variant — so the nominal and the stable MPC of a
trial see the same command and the same pyramid.

Pyramid placement (:func:`pyramid_stairs`): the pyramid (square, axis-aligned,
a ``TOP_SIZE`` = 0.6 m top platform, ``L`` levels of the drawn rise and go,
half-width ``h = TOP_SIZE / 2 + (L - 1) go``) is centred on the *commanded
path*: the arc of radius ``v / ω`` the command traces from the initial CoM
(at the origin, heading +x) once the planner starts. Its centre is the first
point of the path (``PATH_STEP`` = 1 cm apart) at which the path's first
``FIRST_RISER_X`` = 0.45 m and Aliengo's starting feet stay off it (the feet
``FIRST_RISER_X - FRONT_FEET_X`` = 0.21 m from it): on a straight path the
first riser is 0.45 m ahead of the initial CoM. The *exit* is where the path
next gets ``CROSS_MARGIN`` = 0.3 m beyond the bottom level (hind feet down
too), ``exit_distance`` of path from the start. A trial lasts the campaign's
duration ``T``, or longer when needed to reach the exit: at least
``t0 + exit_distance / v + CROSS_TIME_MARGIN_S``, rounded up to
``DURATION_STEP_S``. The pyramid gets the most levels (at most
``MAX_LEVELS`` = 4) whose exit is reached within ``T``, else ``MIN_LEVELS`` =
2. A path that turns too tightly to cross a 2-level pyramid (the circle
does not leave it, or it covers the start) gets the largest yaw rate towards
0, in twentieths of the drawn one, whose path crosses; the record keeps both.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

from layered_locomotion.exceptions import ConfigError

PAYLOADS_KG: tuple[float, ...] = (0.0, 10.0, 15.0)
TERRAINS: tuple[str, ...] = ("flat", "stairs")
VARIANTS: tuple[str, ...] = ("nominal", "stable")
DEFAULT_TRIALS = 50
DEFAULT_SEED = 0

FORWARD_SPEED_RANGE = (0.1, 0.3)  # [m/s]
YAW_RATE_RANGE = (-0.2, 0.2)  # [rad/s]
RISE_RANGE = (0.05, 0.10)  # [m]
GO_RANGE = (0.5, 1.0)  # [m]

FIRST_RISER_X = 0.45  # [m] ahead of the initial CoM (Aliengo's front feet are at +0.24 m)
FRONT_FEET_X = 0.24  # [m] front feet ahead of the CoM in Aliengo's nominal stance
TOP_SIZE = 0.6  # [m] side of the pyramid's top platform
CROSS_MARGIN = 0.3  # [m] CoM past the far riser for a crossing to count (hind feet down)
MIN_LEVELS = 2
MAX_LEVELS = 4
FEET_Y = 0.13  # [m] feet beside the CoM in Aliengo's nominal stance
PATH_STEP = 0.01  # [m] spacing of the commanded path's samples for placement
CROSS_TIME_MARGIN_S = 2.0  # [s] walking after the exit (the robot may lag the command)
DURATION_STEP_S = 0.5  # [s] stairs trial durations are multiples of this
YAW_LIMIT_STEPS = 20  # a too tight turn is reduced in twentieths of the drawn yaw rate


@dataclass(frozen=True)
class TrialSpec:
    """One trial of the grid.

    Attributes:
        payload_kg: unmodelled payload on the trunk [kg] (0: none).
        terrain: ``"flat"`` or ``"stairs"``.
        variant: MPC kind (``"nominal"``, ``"stable"``, or any installed MPC plugin).
        trial: index of the trial within its cell (0-based).
        seed: the trial's seed (:func:`derive_seed`; independent of the variant).
    """

    payload_kg: float
    terrain: str
    variant: str
    trial: int
    seed: int

    @property
    def key(self) -> tuple[float, str, str, int]:
        return trial_key(self.payload_kg, self.terrain, self.variant, self.trial)

    def __str__(self) -> str:
        return f"{self.terrain} {self.payload_kg:g} kg {self.variant} #{self.trial}"


def trial_key(payload_kg: float, terrain: str, variant: str, trial: int) -> tuple[float, str, str, int]:
    """The key of a trial (and of its record in ``trials.jsonl``)."""
    return (float(payload_kg), str(terrain), str(variant), int(trial))


def record_key(record: Mapping[str, Any]) -> tuple[float, str, str, int]:
    return trial_key(record["payload_kg"], record["terrain"], record["variant"], record["trial"])


def derive_seed(campaign_seed: int, payload_kg: float, terrain: str, trial: int) -> int:
    """A 32-bit trial seed from the campaign seed and (payload, terrain, trial):
    a ``numpy.random.SeedSequence`` spawn key of (payload in grams, CRC-32 of
    the terrain name, trial index). The variant is deliberately not an input."""
    grams = int(round(float(payload_kg) * 1000.0))
    if grams < 0:
        raise ConfigError(f"payload must be non-negative, got {payload_kg} kg", path="payloads")
    sequence = np.random.SeedSequence(
        entropy=int(campaign_seed), spawn_key=(grams, zlib.crc32(terrain.encode()), int(trial))
    )
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def make_specs(
    *, trials: int, payloads: Sequence[float], terrains: Sequence[str], variants: Sequence[str], seed: int
) -> list[TrialSpec]:
    """The campaign's trials, trial index major so early results cover every cell."""
    if trials < 1:
        raise ConfigError(f"need at least one trial per cell, got {trials}", path="trials")
    unknown = sorted(set(terrains) - set(TERRAINS))
    if unknown:
        raise ConfigError(f"unknown terrains {unknown}; terrains are {', '.join(TERRAINS)}", path="terrains")
    for name, values in (("payloads", payloads), ("terrains", terrains), ("variants", variants)):
        if not values:
            raise ConfigError(f"no {name} given", path=name)
        if len(set(values)) != len(values):
            raise ConfigError(f"repeated {name}: {list(values)}", path=name)
    return [
        TrialSpec(float(payload), terrain, variant, index, derive_seed(seed, payload, terrain, index))
        for index in range(trials)
        for terrain in terrains
        for payload in payloads
        for variant in variants
    ]


@dataclass(frozen=True)
class TrialSample:
    """What a trial's seed draws (always in this order).

    Attributes:
        forward_speed: commanded forward speed [m/s].
        yaw_rate: commanded yaw rate [rad/s].
        rise: stair height [m] (stairs trials).
        go: stair depth [m] (stairs trials).
    """

    forward_speed: float
    yaw_rate: float
    rise: float
    go: float


def sample_trial(seed: int) -> TrialSample:
    """The command and stair dimensions of the trial with ``seed``."""
    rng = np.random.default_rng(seed)
    return TrialSample(
        forward_speed=float(rng.uniform(*FORWARD_SPEED_RANGE)),
        yaw_rate=float(rng.uniform(*YAW_RATE_RANGE)),
        rise=float(rng.uniform(*RISE_RANGE)),
        go=float(rng.uniform(*GO_RANGE)),
    )


class PyramidPlacement(NamedTuple):
    """A stairs trial's pyramid and the time to cross it.

    Attributes:
        terrain: the ``scenario.terrain`` mapping (``kind: pyramid_stairs``).
        yaw_rate: the commanded yaw rate [rad/s] (the drawn one unless limited).
        exit_distance: path length from the start to the exit [m].
        duration_s: the trial's duration [s] (at least the campaign's).
    """

    terrain: dict[str, Any]
    yaw_rate: float
    exit_distance: float
    duration_s: float


def commanded_path(forward_speed: float, yaw_rate: float, distance: np.ndarray) -> np.ndarray:
    """Points (n, 2) [m] of the commanded path ``distance`` (n,) [m] along it
    from the origin, heading +x: an arc of curvature ``ω / v`` [1/m]."""
    curvature = yaw_rate / forward_speed
    s = np.asarray(distance, float)
    if abs(curvature) < 1e-9:
        return np.column_stack([s, np.zeros_like(s)])
    turn = curvature * s
    return np.column_stack([np.sin(turn) / curvature, (1.0 - np.cos(turn)) / curvature])


def _square_distance(points: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Chebyshev distance [m] of points from an axis-aligned square's centre (inside: below its half-width)."""
    return np.max(np.abs(np.asarray(points, float) - centre), axis=-1)


def crossing_on_path(forward_speed: float, yaw_rate: float, half_width: float) -> tuple[np.ndarray, float] | None:
    """Centre [m] of a pyramid of bottom half-width ``half_width`` [m] on the
    commanded path and the path length to its exit [m] (module docstring), or
    ``None`` if the path never crosses it (it turns too tightly)."""
    curvature = abs(yaw_rate / forward_speed)
    loop = 2.0 * math.pi / curvature if curvature > 1e-9 else math.inf
    length = min(2.0 * loop, FIRST_RISER_X + 4.0 * half_width + CROSS_MARGIN + 1.0)
    distance = np.arange(0.0, length + PATH_STEP, PATH_STEP)
    path = commanded_path(forward_speed, yaw_rate, distance)
    approach = path[distance <= FIRST_RISER_X + 1e-9]
    feet = np.array([[x, y] for x in (FRONT_FEET_X, -FRONT_FEET_X) for y in (FEET_Y, -FEET_Y)])
    feet_gap = half_width + FIRST_RISER_X - FRONT_FEET_X
    for index in np.flatnonzero((distance > FIRST_RISER_X) & (distance < min(loop, length))):
        centre = path[index]
        if np.any(_square_distance(approach, centre) < half_width - 1e-9):
            continue
        if np.any(_square_distance(feet, centre) < feet_gap - 1e-9):
            continue
        beyond = np.flatnonzero(_square_distance(path[index:], centre) >= half_width + CROSS_MARGIN)
        if beyond.size == 0:
            return None  # the whole circle stays within the pyramid's reach
        return centre, float(distance[index + beyond[0]])
    return None


def pyramid_stairs(sample: TrialSample, *, duration_s: float, start_time_s: float) -> PyramidPlacement:
    """The pyramid of a stairs trial on its commanded path, the commanded yaw
    rate and the trial's duration; the rule is in the module docstring.

    Args:
        sample: the trial's draw (speed, yaw rate, rise, go).
        duration_s: the campaign's trial duration T [s] (the shortest a trial lasts).
        start_time_s: time the gait planner starts walking t0 [s].
    """
    speed, go = sample.forward_speed, sample.go
    if not speed > 0:
        raise ConfigError(f"a stairs trial needs a positive forward speed, got {speed} m/s", path="forward_speed")

    def half_width(levels: int) -> float:
        return TOP_SIZE / 2.0 + (levels - 1) * go

    def time_to_cross(exit_distance: float) -> float:
        return start_time_s + exit_distance / speed + CROSS_TIME_MARGIN_S

    yaw_rate = sample.yaw_rate
    crossing = crossing_on_path(speed, yaw_rate, half_width(MIN_LEVELS))
    for step in range(1, YAW_LIMIT_STEPS + 1):
        if crossing is not None:
            break
        yaw_rate = sample.yaw_rate * (YAW_LIMIT_STEPS - step) / YAW_LIMIT_STEPS
        crossing = crossing_on_path(speed, yaw_rate, half_width(MIN_LEVELS))
    assert crossing is not None  # a straight path crosses any pyramid
    levels = MIN_LEVELS
    for more in range(MAX_LEVELS, MIN_LEVELS, -1):
        candidate = crossing_on_path(speed, yaw_rate, half_width(more))
        if candidate is not None and time_to_cross(candidate[1]) <= duration_s:
            levels, crossing = more, candidate
            break
    centre, exit_distance = crossing
    needed = math.ceil(time_to_cross(exit_distance) / DURATION_STEP_S - 1e-9) * DURATION_STEP_S
    terrain = {
        "kind": "pyramid_stairs",
        "rise": sample.rise,
        "go": go,
        "levels": levels,
        "top_size": TOP_SIZE,
        "center": [float(centre[0]), float(centre[1])],
    }
    return PyramidPlacement(terrain, float(yaw_rate), exit_distance, float(max(duration_s, needed)))
