"""Paper Fig. 1: "Do we need the stabilizing constraints?"

The reduced model (a floating mass with two rectangular feet, CoM height
0.53 m, no disturbance) walks the authors' footstep sequence with each MPC
variant in three cases: (a) N = 12, Δ = 0.1 s; (b) N = 10, Δ = 0.1 s;
(c) N = 12, Δ = 0.2 s. The MPC runs once per knot (10 Hz, 10 Hz, 5 Hz).

A case *succeeds* when the CoM ends near the last mid-feet point — within
0.1 m of it in x and y and within 0.01 m of the 0.53 m height — with the CoM and
the angular momentum bounded throughout: the run completes without the
simulator reporting a fall or divergence (CoM height within 0.25 m of its
start) and ‖h_ang‖/m stays below 1 m²/s. The largest height error over the run
is reported separately (``max_com_z_error``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from layered_locomotion.experiments.common import (
    CaseProgress,
    format_table,
    run_config_dict,
    run_parallel,
    write_table,
)

COM_HEIGHT = 0.53
FINAL_TOLERANCE_XY = 0.1  # [m]
HEIGHT_TOLERANCE = 0.01  # [m], on the final CoM height
MOMENTUM_BOUND = 1.0  # [m^2/s], on ‖h_ang‖/m throughout
CASES: dict[str, tuple[int, float]] = {"a": (12, 0.1), "b": (10, 0.1), "c": (12, 0.2)}
VARIANTS = ("nominal", "stable")


def base_config(variant: str, horizon_knots: int, knot_dt: float) -> dict[str, Any]:
    """The stack of one case: MPC rate = 1 / Δ, sim 1 kHz, plugin defaults otherwise."""
    mpc_rate = 1.0 / knot_dt
    return {
        "name": f"fig1_{variant}_N{horizon_knots}_dt{knot_dt}",
        "robot": {"kind": "floating_mass", "mass": 56.7, "friction": 0.33},
        "schedule": {
            "base_rate_hz": 1000.0,
            "rates": {"planner": mpc_rate, "mpc": mpc_rate, "wbc": 1000.0, "sim": 1000.0},
            "duration_s": 30.0,
        },
        "planner": {"kind": "footsteps", "footsteps": "builtin:fig1", "com_height": COM_HEIGHT},
        "mpc": {"kind": variant, "horizon_knots": horizon_knots, "knot_dt": knot_dt},
        "wbc": {"kind": "passthrough"},
        "sim": {"kind": "centroidal"},
    }


@dataclass(frozen=True)
class Fig1Job:
    case: str
    variant: str
    overrides: tuple[str, ...] = field(default=())

    def __str__(self) -> str:
        return f"case {self.case} ({self.variant})"


def final_target() -> np.ndarray:
    """Last mid-feet point of the footstep plan (the spline's last waypoint)."""
    from layered_locomotion.config.robot import FloatingMassRobot
    from layered_locomotion.planning.footsteps import contact_plan_from_footsteps, load_footsteps, mid_support_waypoints

    plan = contact_plan_from_footsteps(load_footsteps("builtin:fig1"), FloatingMassRobot().corners())
    return mid_support_waypoints(plan, height=COM_HEIGHT)[1][-1]


def run_case(job: Fig1Job) -> dict[str, Any]:
    horizon, knot_dt = CASES[job.case]
    result = run_config_dict(
        base_config(job.variant, horizon, knot_dt), overrides=job.overrides, progress=CaseProgress("fig1", job)
    )
    log = result.log
    mass = 56.7
    com = log["com"]
    momentum = np.linalg.norm(log["angular_momentum"], axis=1) / mass
    target = final_target()
    final = com[-1]
    max_z_error = float(np.max(np.abs(com[:, 2] - COM_HEIGHT)))
    success = bool(
        result.success
        and abs(final[0] - target[0]) < FINAL_TOLERANCE_XY
        and abs(final[1] - target[1]) < FINAL_TOLERANCE_XY
        and abs(final[2] - COM_HEIGHT) < HEIGHT_TOLERANCE
        and np.max(momentum) < MOMENTUM_BOUND
    )
    every = 10  # 100 Hz series for the plots
    return {
        "row": {
            "case": job.case,
            "variant": job.variant,
            "horizon_knots": horizon,
            "dt": knot_dt,
            "success": success,
            "completed": result.completed,
            "fell": result.fell,
            "sim_time_s": result.sim_time_s,
            "final_com": [float(v) for v in final],
            "final_target": [float(v) for v in target],
            "max_com_z_error": max_z_error,
            "max_angular_momentum_norm": float(np.max(momentum)),
            "mpc_solve_ms_median": result.median_solve_ms()["mpc"],
            "mpc_failures": int(result.fallbacks["mpc"]),
            "overrides": list(job.overrides),
        },
        "series": {
            "time": log["time"][::every],
            "com": com[::every],
            "com_reference": log["com_reference"][::every],
            "angular_momentum_norm": momentum[::every],
        },
    }


def plot_case(path: Path, case: str, runs: dict[str, dict[str, Any]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    horizon, knot_dt = CASES[case]
    figure, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    colors = {"nominal": "tab:red", "stable": "tab:blue"}
    longest = max(runs.values(), key=lambda run: len(run["series"]["time"]))["series"]
    for axis_index in range(3):
        axes[axis_index].plot(longest["time"], longest["com_reference"][:, axis_index], "k--", lw=0.8, label="reference")
    for variant, run in runs.items():
        series, row = run["series"], run["row"]
        label = f"{variant} ({'success' if row['success'] else 'failure'})"
        for axis_index, name in enumerate("xyz"):
            axes[axis_index].plot(series["time"], series["com"][:, axis_index], color=colors.get(variant), label=label)
            axes[axis_index].set_ylabel(f"CoM {name} [m]")
        axes[3].plot(series["time"], series["angular_momentum_norm"], color=colors.get(variant), label=label)
    axes[2].set_ylim(COM_HEIGHT - 0.05, COM_HEIGHT + 0.05)
    axes[3].set_ylabel("‖h_ang‖/m [m²/s]")
    axes[3].set_xlabel("time [s]")
    axes[0].legend(loc="upper left", fontsize=8)
    figure.suptitle(f"Fig. 1 case ({case}): N = {horizon}, Δ = {knot_dt} s — {', '.join(runs)}")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def run_fig1(
    out_dir: Path,
    *,
    cases: tuple[str, ...] = tuple(CASES),
    variants: tuple[str, ...] = VARIANTS,
    overrides: dict[str, tuple[str, ...]] | None = None,
    workers: int = 2,
) -> list[dict[str, Any]]:
    """Run the cases, write ``results.json``/``results.csv`` and one PNG per case,
    print the table, and return the rows."""
    overrides = overrides or {}
    jobs = [Fig1Job(case, variant, tuple(overrides.get(variant, ()))) for case in cases for variant in variants]
    outputs = run_parallel(run_case, jobs, workers=workers, label="fig1")
    rows = [output["row"] for output in outputs]
    write_table(out_dir, "results", rows, key="cases")
    for case in cases:
        runs = {job.variant: output for job, output in zip(jobs, outputs) if job.case == case}
        plot_case(out_dir / f"case_{case}.png", case, runs)
    print(
        format_table(
            rows,
            ["case", "variant", "horizon_knots", "dt", "success", "final_com", "max_com_z_error",
             "max_angular_momentum_norm", "mpc_solve_ms_median", "mpc_failures"],
        )
    )
    return rows
