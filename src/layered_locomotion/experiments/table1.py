"""Paper Table I: success rate and CoM-height tracking error of both MPC
variants on the Aliengo quadruped, over randomised trials.

Cells: unmodelled payload on the trunk (0, 10, 15 kg) × terrain (flat, a
pyramid of stairs) × MPC variant (nominal, stable); 50 trials per cell in the
paper. Each trial draws, from its own seed:

* a command: forward speed ~ U[0.1, 0.3) m/s, yaw rate ~ U[-0.2, 0.2) rad/s;
* stairs: rise ~ U[0.05, 0.10) m, go ~ U[0.5, 1.0) m (drawn for flat trials too,
  unused, so the draw order never depends on the terrain).

The trial seed comes from the campaign seed and (payload, terrain, trial
index) only — not from the variant — so the nominal and the stable MPC of a
trial see the same command and the same pyramid.

A trial *succeeds* when the run completes without the simulator reporting a
fall (:attr:`RunResult.success`; MuJoCo: a robot geom other than a foot
touches the ground, or the CoM sinks below ``sim.fall_height_fraction`` of its
initial height above the feet). Its CoM-z error is the
mean absolute difference between the measured CoM height (the controller
model's CoM, payload excluded) and the planner's CoM-height reference, over
every simulator step at which a plan exists (the recorder's ``com`` and
``com_reference`` columns); cells average it over their successful trials.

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

import copy
import dataclasses
import hashlib
import json
import math
import sys
import time as wall
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, NamedTuple, Sequence

import numpy as np

from layered_locomotion.config.stack import StackConfig, apply_overrides, config_from_dict, read_yaml
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.experiments.campaign import (
    TRIALS,
    CampaignProgress,
    TrialStore,
    campaign_lock,
    check_manifest,
    json_safe,
    run_campaign,
)
from layered_locomotion.experiments.provenance import provenance
from layered_locomotion.experiments.executors import TrialExecutor, make_executor

# ---------------------------------------------------------------- the setup

PAYLOADS_KG: tuple[float, ...] = (0.0, 10.0, 15.0)
TERRAINS: tuple[str, ...] = ("flat", "stairs")
VARIANTS: tuple[str, ...] = ("nominal", "stable")
DEFAULT_TRIALS = 50
DEFAULT_SEED = 0
DEFAULT_DURATION_S = 10.0  # [s]: ~8 s wall per trial with 2 workers here; see docs/experiments.md
BASE_CONFIG_CANDIDATES = ("configs/aliengo_table1.yaml", "configs/aliengo_trot_flat.yaml")

DEFAULT_VARIANT_OVERRIDES: dict[str, tuple[str, ...]] = {
    # The paper's quadruped gains K1 = diag(1, 1, 10), K2 = diag(1, 4, 10)
    # (DESIGN §3), a faster adaptation, and θ̂ in the prediction: the stable
    # MPC's own options, which the shared base config cannot hold.
    "stable": (
        "mpc.k1=[1.0,1.0,10.0]",
        "mpc.k2=[1.0,4.0,10.0]",
        "mpc.adaptation_gain=10.0",
        "mpc.predict_with_estimate=true",
    ),
}
"""Per-variant overrides used for a variant when none are given for it."""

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

# Fields of a trial record that measure this machine, not the trial (differ between runs).
TIMING_FIELDS = ("wall_time_s", "real_time_factor", "mpc_solve_ms_median")

# Paper Table I: (terrain, payload kg) -> variant -> (success %, CoM-z error mean [m], std [m]).
PAPER: dict[tuple[str, float], dict[str, tuple[float, float, float]]] = {
    ("flat", 0.0): {"nominal": (100, 0.005, 0.004), "stable": (100, 0.002, 0.004)},
    ("flat", 10.0): {"nominal": (100, 0.043, 0.004), "stable": (100, 0.010, 0.007)},
    ("flat", 15.0): {"nominal": (64, 0.112, 0.015), "stable": (94, 0.017, 0.010)},
    ("stairs", 0.0): {"nominal": (100, 0.009, 0.009), "stable": (100, 0.006, 0.008)},
    ("stairs", 10.0): {"nominal": (92, 0.044, 0.010), "stable": (100, 0.011, 0.008)},
    ("stairs", 15.0): {"nominal": (16, 0.120, 0.025), "stable": (88, 0.019, 0.014)},
}


# ---------------------------------------------------------------- trials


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


@dataclass(frozen=True)
class CampaignSettings:
    """What every trial of a campaign shares.

    Attributes:
        base_config: the base stack config as a mapping (read from YAML).
        base_config_path: where it was read from (informative).
        duration_s: simulated duration of each trial [s].
        seed: campaign seed.
        overrides: ``dotted.key=value`` applied to every trial after the trial's own.
        variant_overrides: variant -> ``dotted.key=value`` applied last to that
            variant's trials only (options only one MPC kind has, e.g. the
            stable MPC's gains: the strict config rejects them for the other).
    """

    base_config: Mapping[str, Any]
    base_config_path: str
    duration_s: float
    seed: int
    overrides: tuple[str, ...] = ()
    variant_overrides: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    provenance: Mapping[str, Any] = field(default_factory=dict)

    def overrides_for(self, variant: str) -> list[str]:
        """Every override of a trial of ``variant``, after the trial's own."""
        return [*self.overrides, *self.variant_overrides.get(variant, ())]

    def manifest(self) -> dict[str, Any]:
        """``campaign.json``: everything a trial depends on besides its spec."""
        text = json.dumps(json_safe(self.base_config), sort_keys=True)
        return {
            "experiment": "table1",
            "format": 1,
            "base_config_path": self.base_config_path,
            "base_config_sha256": hashlib.sha256(text.encode()).hexdigest(),
            "base_config": json_safe(self.base_config),
            "duration_s": self.duration_s,
            "seed": self.seed,
            "overrides": list(self.overrides),
            "variant_overrides": {k: list(v) for k, v in sorted(self.variant_overrides.items()) if v},
            "provenance": dict(self.provenance),
            "sampling": {
                "forward_speed": FORWARD_SPEED_RANGE,
                "yaw_rate": YAW_RATE_RANGE,
                "rise": RISE_RANGE,
                "go": GO_RANGE,
                "first_riser_x": FIRST_RISER_X,
                "front_feet_x": FRONT_FEET_X,
                "top_size": TOP_SIZE,
                "cross_margin": CROSS_MARGIN,
                "levels": [MIN_LEVELS, MAX_LEVELS],
            },
        }


MANIFEST_INFO_KEYS = ("base_config_path",)  # not compared on resume


@dataclass(frozen=True)
class TrialJob:
    """A trial and its campaign's settings: what a worker needs."""

    spec: TrialSpec
    settings: CampaignSettings = field(repr=False)


def start_time_of(config: StackConfig) -> float:
    """The gait planner's walking start time [s] (checks the planner has a velocity command)."""
    planner = config.planner
    for name in ("forward_speed", "yaw_rate", "start_time"):
        if not hasattr(planner, name):
            raise ConfigError(
                f"Table I needs a velocity-commanded planner (kind 'gait'); got kind {planner.kind!r}",
                path="planner.kind",
            )
    return float(planner.start_time)


def trial_overrides(
    spec: TrialSpec, settings: CampaignSettings, *, start_time_s: float
) -> tuple[list[str], dict[str, Any]]:
    """The overrides that turn the base config into this trial's, and the
    trial's command and terrain parameters (for the record)."""
    sample = sample_trial(spec.seed)

    def assign(key: str, value: Any) -> str:
        return f"{key}={json.dumps(value)}"  # JSON is YAML: read back exactly

    overrides = [
        assign("mpc.kind", spec.variant),
        assign("planner.forward_speed", sample.forward_speed),
        assign("planner.yaw_rate", sample.yaw_rate),
        assign("schedule.duration_s", settings.duration_s),
        assign("schedule.seed", spec.seed),
    ]
    if spec.payload_kg > 0:
        overrides.append(assign("scenario.payload", {"mass": spec.payload_kg}))
    elif (settings.base_config.get("scenario") or {}).get("payload") is not None:
        overrides.append(assign("scenario.payload", None))
    if spec.terrain == "flat":
        terrain: dict[str, Any] = {"kind": "flat"}
        params = dict(terrain)
    elif spec.terrain == "stairs":
        terrain, mode = pyramid_stairs(sample, duration_s=settings.duration_s, start_time_s=start_time_s)
        params = {**terrain, "mode": mode}
    else:
        raise ConfigError(f"unknown terrain {spec.terrain!r}; terrains are {', '.join(TERRAINS)}", path="terrains")
    overrides.append(assign("scenario.terrain", terrain))
    command = {"forward_speed": sample.forward_speed, "yaw_rate": sample.yaw_rate}
    return overrides, {"command": command, "terrain_params": params}


def trial_config(job: TrialJob) -> tuple[StackConfig, list[str], dict[str, Any]]:
    """The validated stack config of a trial, its overrides and its sampled parameters."""
    settings = job.settings
    base = config_from_dict(
        apply_overrides(copy.deepcopy(dict(settings.base_config)), settings.overrides_for(job.spec.variant)),
        source=settings.base_config_path,
    )
    overrides, sampled = trial_overrides(job.spec, settings, start_time_s=start_time_of(base))
    overrides = [*overrides, *settings.overrides_for(job.spec.variant)]
    data = apply_overrides(copy.deepcopy(dict(settings.base_config)), overrides)
    return config_from_dict(data, source=f"{settings.base_config_path} ({job.spec})"), overrides, sampled


def simulate(config: StackConfig) -> Any:
    """Build and run a stack (the default simulation of a trial)."""
    from layered_locomotion.scheduler import build_stack

    return build_stack(config).run()


class ComZErrors(NamedTuple):
    """|CoM z − reference z| [m] over a trial's rows with a reference: mean,
    max, mean of the squares [m²] and the number of samples (what a std
    pooled over the samples of many trials needs)."""

    mean: float | None
    max: float | None
    square_mean: float | None
    samples: int


def com_z_errors(log: Mapping[str, np.ndarray]) -> ComZErrors:
    com, reference = np.asarray(log["com"], float), np.asarray(log["com_reference"], float)
    if com.ndim != 2 or len(com) == 0:
        return ComZErrors(None, None, None, 0)
    rows = np.isfinite(reference[:, 2]) & np.isfinite(com[:, 2])
    if not rows.any():
        return ComZErrors(None, None, None, 0)
    error = np.abs(com[rows, 2] - reference[rows, 2])
    return ComZErrors(float(np.mean(error)), float(np.max(error)), float(np.mean(error**2)), int(error.size))


def ground_heights(config: StackConfig, log: Mapping[str, np.ndarray]) -> tuple[float, float]:
    """Highest and final ground height under the measured CoM [m] (how far up
    the stairs the robot got)."""
    from layered_locomotion.terrain import TerrainHeight, terrain_boxes

    com = np.asarray(log["com"], float)
    if len(com) == 0:
        return 0.0, 0.0
    height = TerrainHeight(terrain_boxes(config.scenario.terrain, np.random.default_rng(0)))
    rows = com[::10] if len(com) > 10 else com
    values = [height(float(x), float(y)) for x, y in rows[:, :2]]
    return float(max(values)), float(height(float(com[-1, 0]), float(com[-1, 1])))


def _spec_fields(spec: TrialSpec) -> dict[str, Any]:
    return {"payload_kg": float(spec.payload_kg), "terrain": spec.terrain, "variant": spec.variant,
            "trial": spec.trial, "seed": spec.seed}


def run_trial(job: TrialJob, *, simulate: Callable[[StackConfig], Any] = simulate) -> dict[str, Any]:
    """Run one trial and return its record (see docs/experiments.md for the fields).

    Args:
        job: the trial and its campaign's settings.
        simulate: config -> :class:`RunResult` (injectable for tests).
    """
    began = wall.perf_counter()
    config, overrides, sampled = trial_config(job)
    result = simulate(config)
    z_errors = com_z_errors(result.log)
    ground_max, ground_final = ground_heights(config, result.log)
    record = {
        **_spec_fields(job.spec),
        **sampled,
        "duration_s": job.settings.duration_s,
        "success": bool(result.success),
        "completed": bool(result.completed),
        "fell": bool(result.fell),
        "fell_time_s": float(result.sim_time_s) if result.fell else None,
        "sim_time_s": float(result.sim_time_s),
        "error": result.error,
        "exception": None,
        "com_z_error": z_errors.mean,
        "com_z_error_max": z_errors.max,
        "com_z_error_square_mean": z_errors.square_mean,
        "com_z_error_samples": z_errors.samples,
        "ground_height_max_m": ground_max,
        "ground_height_final_m": ground_final,
        "fallbacks": {k: int(v) for k, v in result.fallbacks.items()},
        "mpc_solve_ms_median": result.median_solve_ms().get("mpc"),
        "real_time_factor": float(result.real_time_factor),
        "wall_time_s": wall.perf_counter() - began,
        "overrides": overrides,
    }
    return json_safe(record)


def failure_record(job: TrialJob, error: str) -> dict[str, Any]:
    """The record of a trial whose function raised: a failure with the error text."""
    try:
        sampled = trial_overrides(job.spec, job.settings, start_time_s=_start_time(job.settings))[1]
    except Exception:  # the failure may be in the sampling itself
        sampled = {"command": None, "terrain_params": None}
    return json_safe({
        **_spec_fields(job.spec),
        **sampled,
        "duration_s": job.settings.duration_s,
        "success": False,
        "completed": False,
        "fell": False,
        "fell_time_s": None,
        "sim_time_s": None,
        "error": None,
        "exception": error,
        "com_z_error": None,
        "com_z_error_max": None,
        "com_z_error_square_mean": None,
        "com_z_error_samples": 0,
        "ground_height_max_m": None,
        "ground_height_final_m": None,
        "fallbacks": None,
        "mpc_solve_ms_median": None,
        "real_time_factor": None,
        "wall_time_s": None,
        "overrides": None,
    })


def _start_time(settings: CampaignSettings) -> float:
    base = apply_overrides(copy.deepcopy(dict(settings.base_config)), settings.overrides)
    return start_time_of(config_from_dict(base, source=settings.base_config_path))


# ---------------------------------------------------------------- the grid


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


def aggregate(
    records: Sequence[Mapping[str, Any]], *, payloads: Sequence[float], terrains: Sequence[str], variants: Sequence[str]
) -> list[dict[str, Any]]:
    """One entry per (payload, terrain, variant), in terrain, payload, variant
    order: trials, success rate (fraction), CoM-z error mean (of the
    successful trials' means), two stds — ``com_z_error_std`` across the
    successful trials' means and ``com_z_error_std_pooled`` over all their
    time samples (``None`` where a record lacks the samples) — and the
    paper's numbers where it has them."""
    cells = []
    for terrain in terrains:
        for payload in payloads:
            for variant in variants:
                mine = [
                    r for r in records
                    if float(r["payload_kg"]) == float(payload) and r["terrain"] == terrain and r["variant"] == variant
                ]
                successes = [r for r in mine if r.get("success")]
                errors = np.array([r["com_z_error"] for r in successes if r.get("com_z_error") is not None], float)
                pooled = _pooled_std(successes)
                paper = PAPER.get((terrain, float(payload)), {}).get(variant)
                cells.append({
                    "payload_kg": float(payload),
                    "terrain": terrain,
                    "variant": variant,
                    "trials": len(mine),
                    "successes": len(successes),
                    "success_rate": len(successes) / len(mine) if mine else None,
                    "com_z_error_mean": float(np.mean(errors)) if len(errors) else None,
                    "com_z_error_std": float(np.std(errors)) if len(errors) else None,
                    "com_z_error_std_pooled": pooled,
                    "exceptions": sum(1 for r in mine if r.get("exception")),
                    "paper_success_rate": paper[0] / 100.0 if paper else None,
                    "paper_com_z_error_mean": paper[1] if paper else None,
                    "paper_com_z_error_std": paper[2] if paper else None,
                })
    return cells


def _pooled_std(records: Sequence[Mapping[str, Any]]) -> float | None:
    """Std of |CoM z error| over every time sample of ``records`` [m]."""
    if not records or any(r.get("com_z_error_square_mean") is None for r in records):
        return None
    counts = np.array([r["com_z_error_samples"] for r in records], float)
    means = np.array([r["com_z_error"] for r in records], float)
    squares = np.array([r["com_z_error_square_mean"] for r in records], float)
    total = counts.sum()
    mean = float(counts @ means / total)
    return float(np.sqrt(max(counts @ squares / total - mean**2, 0.0)))


def _percent(value: float | None) -> str:
    return "—" if value is None else f"{100.0 * value:.0f}"


def _error(mean: float | None, std: float | None, pooled: float | None = None) -> str:
    """``mean±std`` [m] (4 decimals: the stds are ~1e-4), and the pooled std in brackets."""
    if mean is None:
        return "—"
    return f"{mean:.4f}±{std:.4f}" + (f" [{pooled:.4f}]" if pooled is not None else "")


def format_table1(cells: Sequence[Mapping[str, Any]], *, variants: Sequence[str]) -> str:
    """Table I's layout: per terrain and payload, success [%] of each variant
    and each variant's CoM-z error mean±std [m], ours next to the paper's."""
    by_cell = {(c["terrain"], c["payload_kg"], c["variant"]): c for c in cells}
    groups = [("", ["terrain", "payload", "trials"]), (f"success % {'/'.join(variants)}", ["ours", "paper"])]
    groups += [(f"CoM-z error {variant} [m]", ["ours", "paper"]) for variant in variants]
    rows = []
    for terrain, payload in dict.fromkeys((c["terrain"], c["payload_kg"]) for c in cells):
        mine = [by_cell[(terrain, payload, v)] for v in variants]
        row = [terrain, f"{payload:g} kg", "/".join(str(c["trials"]) for c in mine),
               "/".join(_percent(c["success_rate"]) for c in mine),
               "/".join(_percent(c["paper_success_rate"]) for c in mine)]
        for cell in mine:
            row += [_error(cell["com_z_error_mean"], cell["com_z_error_std"], cell.get("com_z_error_std_pooled")),
                    _error(cell["paper_com_z_error_mean"], cell["paper_com_z_error_std"])]
        rows.append(row)
    names = [name for _, columns in groups for name in columns]
    widths = [max(len(name), *(len(row[i]) for row in rows)) for i, name in enumerate(names)]
    top, index = [], 0
    for label, columns in groups:  # a group label spans its columns; widen the last if needed
        span = sum(widths[index: index + len(columns)]) + 2 * (len(columns) - 1)
        if len(label) > span:
            widths[index + len(columns) - 1] += len(label) - span
            span = len(label)
        top.append(label.ljust(span))
        index += len(columns)

    def line(values: Sequence[str]) -> str:
        return "  ".join(v.ljust(w) for v, w in zip(values, widths)).rstrip()

    title = ("Table I — success rate and CoM-z error over the successful trials, ours then the paper's: "
             "mean±std across trials [std pooled over time samples]")
    body = [line(row) for row in rows]
    return "\n".join([title, "  ".join(top).rstrip(), line(names), line(["-" * w for w in widths]), *body])


def plot_table1(out_dir: Path, cells: Sequence[Mapping[str, Any]], *, variants: Sequence[str]) -> list[Path]:
    """``table1_success.png`` and ``table1_com_z_error.png``: ours (solid) and
    the paper's (hatched) per payload, one panel per terrain."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    terrains = list(dict.fromkeys(c["terrain"] for c in cells))
    payloads = list(dict.fromkeys(c["payload_kg"] for c in cells))
    by_cell = {(c["terrain"], c["payload_kg"], c["variant"]): c for c in cells}
    colors = {"nominal": "tab:red", "stable": "tab:blue"}
    width = 0.8 / (2 * len(variants))
    paths = []
    for name, ylabel in (("success", "success rate [%]"), ("com_z_error", "CoM-z error [m]")):
        figure, axes = plt.subplots(1, len(terrains), figsize=(5.5 * len(terrains), 4), squeeze=False, sharey=True)
        for axis, terrain in zip(axes[0], terrains):
            for v_index, variant in enumerate(variants):
                color = colors.get(variant, f"C{v_index + 2}")
                for source, offset, hatch, alpha in (("ours", 0, None, 0.9), ("paper", 1, "//", 0.35)):
                    xs, ys, errs = [], [], []
                    for p_index, payload in enumerate(payloads):
                        cell = by_cell[(terrain, payload, variant)]
                        prefix = "" if source == "ours" else "paper_"
                        if name == "success":
                            value = cell[f"{prefix}success_rate"]
                            value, spread = (None if value is None else 100.0 * value), 0.0
                        else:
                            value, spread = cell[f"{prefix}com_z_error_mean"], cell[f"{prefix}com_z_error_std"]
                        if value is None:
                            continue
                        xs.append(p_index - 0.4 + width * (2 * v_index + offset + 0.5))
                        ys.append(value)
                        errs.append(spread or 0.0)
                    bars = axis.bar(
                        xs, ys, width, yerr=errs if name != "success" else None, capsize=3, color=color,
                        alpha=alpha, hatch=hatch, edgecolor=color, label=f"{variant} ({source})",
                    )
                    if name == "success":
                        axis.bar_label(bars, fmt="%.0f", fontsize=7)
            axis.set_xticks(range(len(payloads)), [f"{p:g} kg" for p in payloads])
            axis.set_title(terrain)
            axis.set_ylabel(ylabel)
            if name == "success":
                axis.set_ylim(0, 112)
            axis.grid(axis="y", alpha=0.3)
        handles, labels = axes[0][0].get_legend_handles_labels()
        figure.legend(handles, labels, loc="lower center", ncol=2 * len(variants), fontsize=8, frameon=False)
        figure.suptitle(f"Table I: {ylabel} (solid: ours, hatched: paper)")
        figure.tight_layout(rect=(0, 0.07, 1, 1))
        path = out_dir / f"table1_{name}.png"
        figure.savefig(path, dpi=110)
        plt.close(figure)
        paths.append(path)
    return paths


# ---------------------------------------------------------------- the campaign


def default_base_config(root: Path | None = None) -> Path:
    """``configs/aliengo_table1.yaml`` if it exists, else ``configs/aliengo_trot_flat.yaml``,
    relative to ``root`` (default: the working directory, then this source checkout)."""
    roots = [root] if root is not None else [Path.cwd(), Path(__file__).resolve().parents[3]]
    for base in roots:
        for candidate in BASE_CONFIG_CANDIDATES:
            if (base / candidate).is_file():
                return base / candidate
    raise ConfigError(
        f"no base config found ({' or '.join(BASE_CONFIG_CANDIDATES)} under {roots[0]}); pass --base-config",
        path="base_config",
    )


class _Progress:
    """tqdm bar: trials done, ETA, running success per variant."""

    def __init__(self, total: int, variants: Sequence[str], *, quiet: bool) -> None:
        self.total, self.variants, self.quiet = total, tuple(variants), quiet
        self.counts = {v: [0, 0] for v in self.variants}
        self.bar: Any = None

    def start(self, finished: Sequence[Mapping[str, Any]], pending: int) -> None:
        for record in finished:
            self._count(record)
        if self.quiet:
            return
        from tqdm import tqdm

        self.bar = tqdm(total=self.total, initial=self.total - pending, unit="trial", desc="table1",
                        file=sys.stderr, dynamic_ncols=True, smoothing=0.0)
        self._postfix()

    def _count(self, record: Mapping[str, Any]) -> None:
        counts = self.counts.setdefault(record["variant"], [0, 0])
        counts[0] += bool(record.get("success"))
        counts[1] += 1

    def _postfix(self) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(
                " ".join(f"{v} {s}/{n} ok" for v, (s, n) in self.counts.items()), refresh=True
            )

    def update(self, progress: CampaignProgress) -> None:
        record = progress.record
        self._count(record)
        if self.bar is None:
            return
        if record.get("exception"):
            first = str(record["exception"]).splitlines()[0]
            self.bar.write(f"trial {record['terrain']} {record['payload_kg']:g} kg {record['variant']} "
                           f"#{record['trial']} raised: {first}")
        self.bar.update(1)
        self._postfix()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run_table1(
    out_dir: Path,
    *,
    trials: int = DEFAULT_TRIALS,
    payloads: Sequence[float] = PAYLOADS_KG,
    terrains: Sequence[str] = TERRAINS,
    variants: Sequence[str] = VARIANTS,
    seed: int = DEFAULT_SEED,
    duration_s: float = DEFAULT_DURATION_S,
    base_config: str | Path | None = None,
    overrides: Sequence[str] = (),
    variant_overrides: Mapping[str, Sequence[str]] | None = None,
    workers: int = 2,
    executor: str | TrialExecutor = "local",
    scheduler_address: str | None = None,
    quiet: bool = False,
    plots: bool = True,
    trial_function: Callable[[TrialJob], dict[str, Any]] = run_trial,
    allow_dirty: bool = False,
    source: Path | None = None,
) -> list[dict[str, Any]]:
    """Run (or resume) the Table I campaign in ``out_dir`` and return ``results.json``'s cells.

    Writes ``campaign.json`` (first run), appends to ``trials.jsonl`` as trials
    finish, then writes ``results.json`` and the plots and prints the table.

    Args:
        trials: trials per cell. payloads: [kg]. terrains: of :data:`TERRAINS`.
        variants: MPC kinds. seed: campaign seed. duration_s: per trial [s].
        base_config: stack YAML (default :func:`default_base_config`).
        overrides: ``dotted.key=value`` applied to every trial.
        variant_overrides: variant -> overrides for that variant's trials only.
        workers: parallel trials (``local``: processes, 1 = in-process; ``dask``: local cluster size).
        executor: ``"local"``, ``"dask"``, or a :class:`TrialExecutor` instance.
        scheduler_address: Dask scheduler (``tcp://host:8786``); none starts a LocalCluster.
        quiet: no progress bar and no table print.
        trial_function: job -> record (injectable for tests; must be picklable
            for process/Dask executors).
        allow_dirty: run from a checkout with uncommitted changes (recorded in
            ``campaign.json``'s ``provenance``; refused otherwise).
        source: the code's checkout (default: the one the package runs from).

    ``campaign.json`` records the ``provenance`` (commit, dirty, versions);
    resuming with another commit or other versions is refused.
    """
    out_dir = Path(out_dir)
    path = Path(base_config) if base_config is not None else default_base_config()
    data = read_yaml(path)
    settings = CampaignSettings(
        base_config=data, base_config_path=str(path), duration_s=float(duration_s), seed=int(seed),
        overrides=tuple(overrides),
        variant_overrides=_variant_overrides(variant_overrides),
    )
    _check_settings(settings, variants)
    specs = make_specs(trials=trials, payloads=payloads, terrains=terrains, variants=variants, seed=seed)
    settings = dataclasses.replace(settings, provenance=provenance(source, allow_dirty=allow_dirty))
    jobs = [TrialJob(spec, settings) for spec in specs]
    progress = _Progress(len(jobs), variants, quiet=quiet)
    with campaign_lock(out_dir):
        check_manifest(out_dir, settings.manifest(), ignore=MANIFEST_INFO_KEYS)
        runner = (
            make_executor(executor, workers=workers, scheduler_address=scheduler_address)
            if isinstance(executor, str) else executor
        )
        try:
            records = run_campaign(
                jobs,
                key=lambda job: job.spec.key,
                function=trial_function,
                failure=failure_record,
                store=TrialStore(out_dir / TRIALS, record_key),
                executor=runner,
                on_start=progress.start,
                on_record=progress.update,
            )
        finally:
            progress.close()
    cells = aggregate(records, payloads=payloads, terrains=terrains, variants=variants)
    (out_dir / "results.json").write_text(json.dumps(json_safe(cells), indent=2) + "\n")
    if plots:
        plot_table1(out_dir, cells, variants=variants)
    if not quiet:
        print(format_table1(cells, variants=variants))
    return cells


def _variant_overrides(given: Mapping[str, Sequence[str]] | None) -> dict[str, tuple[str, ...]]:
    """The given per-variant overrides; a variant given none gets its
    :data:`DEFAULT_VARIANT_OVERRIDES` (``None``: all defaults)."""
    merged = {variant: tuple(values) for variant, values in DEFAULT_VARIANT_OVERRIDES.items()}
    for variant, values in (given or {}).items():
        if values:
            merged[variant] = tuple(values)
    return merged


def _check_settings(settings: CampaignSettings, variants: Sequence[str]) -> None:
    """Fail before any trial runs: base config valid, a gait planner, duration
    a whole number of ticks, every variant an MPC the stack accepts."""
    if not settings.duration_s > 0:
        raise ConfigError(f"duration must be positive, got {settings.duration_s} s", path="duration")
    for variant in variants:
        data = apply_overrides(copy.deepcopy(dict(settings.base_config)), [
            f"mpc.kind={json.dumps(variant)}", f"schedule.duration_s={settings.duration_s}",
            *settings.overrides_for(variant),
        ])
        start_time_of(config_from_dict(data, source=f"{settings.base_config_path} (variant {variant})"))


__all__ = [
    "CampaignSettings", "TrialJob", "TrialSample", "TrialSpec", "aggregate", "derive_seed", "format_table1",
    "make_specs", "pyramid_stairs", "run_table1", "run_trial", "sample_trial",
]
