"""Running one Table I trial: its stack, its outcome (fall and its cause, how
far up the stairs, whether it crossed them) and its record in ``trials.jsonl``."""

from __future__ import annotations

import time as wall
from typing import Any, Callable, Mapping

import numpy as np

from layered_locomotion.config.stack import StackConfig
from layered_locomotion.experiments.campaign import json_safe
from layered_locomotion.experiments.table1.grid import TrialSpec
from layered_locomotion.experiments.table1.metrics import com_z_errors
from layered_locomotion.experiments.table1.settings import TrialJob, campaign_start_time, trial_config, trial_overrides

# Fields of a trial record that measure this machine, not the trial (differ between runs).
TIMING_FIELDS = ("wall_time_s", "real_time_factor", "mpc_solve_ms_median")


def simulate(config: StackConfig) -> Any:
    """Build and run a stack (the default simulation of a trial)."""
    from layered_locomotion.scheduler import build_stack

    return build_stack(config).run()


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


def crossed_pyramid(config: StackConfig, log: Mapping[str, np.ndarray]) -> bool | None:
    """Whether the robot went over the pyramid: the measured CoM was above its
    top platform, and later the CoM and every foot were on the floor beyond
    it (ground height 0 under each, outside the bottom level). ``None`` for a
    terrain that is not a pyramid of stairs."""
    from layered_locomotion.config.scenario import PyramidStairsTerrain
    from layered_locomotion.planning.footholds import GroundHeights
    from layered_locomotion.terrain import TerrainHeight, terrain_boxes

    terrain = config.scenario.terrain
    if not isinstance(terrain, PyramidStairsTerrain):
        return None
    com = np.asarray(log["com"], float)
    feet = [np.asarray(values, float) for name, values in log.items() if name.startswith("contact/")]
    if len(com) == 0 or not feet:
        return False
    heights = GroundHeights(TerrainHeight(terrain_boxes(terrain, np.random.default_rng(0))))
    top = terrain.levels * terrain.rise
    on_top = np.flatnonzero(heights(com[:, 0], com[:, 1]) >= top - 1e-9)
    if on_top.size == 0:
        return False
    later = slice(int(on_top[0]), None)
    down = heights(com[later, 0], com[later, 1]) <= 0.0
    for foot in feet:
        down &= heights(foot[later, 0], foot[later, 1]) <= 0.0
    return bool(down.any())


def fall_cause_record(cause: Any) -> dict[str, Any] | None:
    """A :class:`~layered_locomotion.messages.FallCause` as a record field:
    ``{"time": 3.21, "kind": "contact", "bodies": ["RL_calf", "step 3"]}``."""
    if cause is None:
        return None
    return {"time": float(cause.time), "kind": cause.kind, "bodies": None if cause.bodies is None else list(cause.bodies)}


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
        "success": bool(result.success),
        "completed": bool(result.completed),
        "fell": bool(result.fell),
        "fell_time_s": float(result.sim_time_s) if result.fell else None,
        "fall_cause": fall_cause_record(result.fall_cause),
        "crossed": crossed_pyramid(config, result.log),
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
        sampled = trial_overrides(job.spec, job.settings, start_time_s=campaign_start_time(job.settings))[1]
    except Exception:  # the failure may be in the sampling itself
        sampled = {"command": None, "terrain_params": None, "duration_s": job.settings.duration_s}
    return json_safe({
        **_spec_fields(job.spec),
        **sampled,
        "success": False,
        "completed": False,
        "fell": False,
        "fell_time_s": None,
        "fall_cause": None,
        "crossed": False if job.spec.terrain == "stairs" else None,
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
