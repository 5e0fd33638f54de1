"""What every trial of a Table I campaign shares, and how a trial's spec turns
the base config into that trial's stack config."""

from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from layered_locomotion.config.stack import StackConfig, apply_overrides, config_from_dict
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.experiments.campaign import json_safe
from layered_locomotion.experiments.table1.grid import (
    CROSS_MARGIN,
    CROSS_TIME_MARGIN_S,
    DURATION_STEP_S,
    FEET_Y,
    FIRST_RISER_X,
    FORWARD_SPEED_RANGE,
    FRONT_FEET_X,
    GO_RANGE,
    MAX_LEVELS,
    MIN_LEVELS,
    PATH_STEP,
    RISE_RANGE,
    TERRAINS,
    TOP_SIZE,
    YAW_RATE_RANGE,
    TrialSpec,
    pyramid_stairs,
    sample_trial,
)

DEFAULT_DURATION_S = 10.0
"""[s] Flat trials' duration, and the shortest a stairs trial lasts (a stairs
trial lasts until the command has crossed its pyramid: grid.pyramid_stairs)."""
BASE_CONFIG_CANDIDATES = ("configs/aliengo_table1.yaml", "configs/aliengo_trot_flat.yaml")

DEFAULT_VARIANT_OVERRIDES: dict[str, tuple[str, ...]] = {
    # The authors' quadruped gains K1 = diag(1, 1, 10), K2 = diag(1, 4, 10)
    # and adaptation gain (DESIGN §3), and eq. 17 as hard constraints as the
    # paper writes it: the stable MPC's own options, which the shared base
    # config cannot hold. The prediction keeps θ̂ out, as the paper's Remark
    # says (`predict_with_estimate=true` is an ablation row, docs/experiments.md).
    "stable": (
        "mpc.k1=[1.0,1.0,10.0]",
        "mpc.k2=[1.0,4.0,10.0]",
        "mpc.adaptation_gain=10.0",
        "mpc.soft_constraints=false",
    ),
}
"""Per-variant overrides used for a variant when none are given for it."""


@dataclass(frozen=True)
class CampaignSettings:
    """What every trial of a campaign shares.

    Attributes:
        base_config: the base stack config as a mapping (read from YAML).
        base_config_path: where it was read from (informative).
        duration_s: simulated duration of each flat trial, the shortest of a stairs trial [s].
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
                "placement": "on_path",
                "feet_y": FEET_Y,
                "path_step": PATH_STEP,
                "cross_time_margin_s": CROSS_TIME_MARGIN_S,
                "duration_step_s": DURATION_STEP_S,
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

    yaw_rate, duration_s = sample.yaw_rate, settings.duration_s
    if spec.terrain == "flat":
        terrain: dict[str, Any] = {"kind": "flat"}
        params = dict(terrain)
    elif spec.terrain == "stairs":
        placement = pyramid_stairs(sample, duration_s=settings.duration_s, start_time_s=start_time_s)
        terrain, yaw_rate, duration_s = placement.terrain, placement.yaw_rate, placement.duration_s
        params = {**terrain, "exit_distance": placement.exit_distance}
    else:
        raise ConfigError(f"unknown terrain {spec.terrain!r}; terrains are {', '.join(TERRAINS)}", path="terrains")
    overrides = [
        assign("mpc.kind", spec.variant),
        assign("planner.forward_speed", sample.forward_speed),
        assign("planner.yaw_rate", yaw_rate),
        assign("schedule.duration_s", duration_s),
        assign("schedule.seed", spec.seed),
    ]
    if spec.payload_kg > 0:
        overrides.append(assign("scenario.payload", {"mass": spec.payload_kg}))
    elif (settings.base_config.get("scenario") or {}).get("payload") is not None:
        overrides.append(assign("scenario.payload", None))
    overrides.append(assign("scenario.terrain", terrain))
    command = {"forward_speed": sample.forward_speed, "yaw_rate": yaw_rate, "yaw_rate_drawn": sample.yaw_rate}
    return overrides, {"command": command, "terrain_params": params, "duration_s": duration_s}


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


def default_base_config(root: Path | None = None) -> Path:
    """``configs/aliengo_table1.yaml`` if it exists, else ``configs/aliengo_trot_flat.yaml``,
    relative to ``root`` (default: the working directory, then this source checkout)."""
    roots = [root] if root is not None else [Path.cwd(), Path(__file__).resolve().parents[4]]
    for base in roots:
        for candidate in BASE_CONFIG_CANDIDATES:
            if (base / candidate).is_file():
                return base / candidate
    raise ConfigError(
        f"no base config found ({' or '.join(BASE_CONFIG_CANDIDATES)} under {roots[0]}); pass --base-config",
        path="base_config",
    )


def merged_variant_overrides(given: Mapping[str, Sequence[str]] | None) -> dict[str, tuple[str, ...]]:
    """The given per-variant overrides; a variant given none gets its
    :data:`DEFAULT_VARIANT_OVERRIDES` (``None``: all defaults)."""
    merged = {variant: tuple(values) for variant, values in DEFAULT_VARIANT_OVERRIDES.items()}
    for variant, values in (given or {}).items():
        if values:
            merged[variant] = tuple(values)
    return merged


def check_settings(settings: CampaignSettings, variants: Sequence[str]) -> None:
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


def campaign_start_time(settings: CampaignSettings) -> float:
    """The gait planner's walking start time [s] under the base config and the
    campaign-wide overrides (no variant's): what a failed trial's record is sampled with."""
    base = apply_overrides(copy.deepcopy(dict(settings.base_config)), settings.overrides)
    return start_time_of(config_from_dict(base, source=settings.base_config_path))
