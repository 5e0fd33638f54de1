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

Pyramid placement (:func:`pyramid_stairs`), with ``D = v (T - t0)`` the
distance the commanded speed ``v`` covers between the planner's start time
``t0`` and the end of the run ``T`` (the yaw rate is ignored for placement):
the pyramid is square, axis-aligned, centred on the start heading (y = 0),
with its first riser ``FIRST_RISER_X`` = 0.45 m ahead of the initial CoM (about
0.2 m ahead of Aliengo's front feet) and a ``TOP_SIZE`` = 0.6 m top platform.
If ``D`` is long enough to walk over a pyramid of at least 2 levels — the CoM
``CROSS_MARGIN`` = 0.3 m past the far riser, so the hind feet are down too —
it has the most levels (at most ``MAX_LEVELS`` = 4) that can be crossed
(``mode: "over"``); otherwise it has as many levels as the front feet can
climb within ``D`` (at least 2, at most 4: ``mode: "onto"``).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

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


def pyramid_stairs(sample: TrialSample, *, duration_s: float, start_time_s: float) -> tuple[dict[str, Any], str]:
    """The pyramid of a stairs trial (``scenario.terrain`` mapping) and its mode
    (``"over"`` or ``"onto"``); the rule is in the module docstring.

    Args:
        sample: the trial's draw (speed, rise, go).
        duration_s: run duration T [s].
        start_time_s: time the gait planner starts walking t0 [s].
    """
    distance = sample.forward_speed * max(duration_s - start_time_s, 0.0)
    go = sample.go
    # Levels L: the far riser is 2 (L - 1) go + TOP_SIZE beyond the first.
    spare = distance - FIRST_RISER_X - TOP_SIZE - CROSS_MARGIN
    crossable = math.floor(spare / (2.0 * go)) + 1 if spare >= 0 else 0
    if crossable >= MIN_LEVELS:
        levels, mode = min(crossable, MAX_LEVELS), "over"
    else:
        reach = distance + FRONT_FEET_X - FIRST_RISER_X  # front feet beyond the first riser
        levels = math.floor(max(reach, 0.0) / go) + 1
        levels, mode = min(max(levels, MIN_LEVELS), MAX_LEVELS), "onto"
    half = TOP_SIZE / 2.0 + (levels - 1) * go
    terrain = {
        "kind": "pyramid_stairs",
        "rise": sample.rise,
        "go": go,
        "levels": levels,
        "top_size": TOP_SIZE,
        "center": [FIRST_RISER_X + half, 0.0],
    }
    return terrain, mode
