"""Running one Table I trial: its stack, its outcome (fall, how far up the
stairs) and its record in ``trials.jsonl``."""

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
        sampled = trial_overrides(job.spec, job.settings, start_time_s=campaign_start_time(job.settings))[1]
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
