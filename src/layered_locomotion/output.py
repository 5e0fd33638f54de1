"""Writing a run's results: ``summary.json``, the time series and plots.

Time-series format (``timeseries.npz``, and ``timeseries.csv`` with one column
per component): every :class:`~layered_locomotion.scheduler.recorder.Recorder`
column, first axis time; vector columns are flattened in the CSV as
``name[0]``, ``name[1]``, ... In the npz, ``/`` in names becomes ``__``.
``solve_times.npz`` holds each layer's step durations [s] in call order.

``mpc_solves.npz`` and ``mpc_solves.csv``: one row per MPC call (residuals,
convergence, eq. 17's quantities; :mod:`~layered_locomotion.scheduler.mpc_solves`).

Plots: ``com.png`` (CoM against its reference, angular momentum),
``forces.png`` (per contact: measured ground force against the MPC's, when the
backend measures forces), ``torques.png`` (joint torques, when commanded),
``stability.png`` (the paper's Fig. 3: ``u_n/m``, ``ν`` and V̇ at the first
knot over time, for any MPC that reports them).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from layered_locomotion.scheduler import RunResult


def write_timeseries(out_dir: Path, log: dict[str, np.ndarray]) -> None:
    np.savez_compressed(out_dir / "timeseries.npz", **{k.replace("/", "__"): v for k, v in log.items()})
    if log:
        rows = len(log["time"])
        _write_csv(out_dir / "timeseries.csv", {k: v for k, v in log.items() if len(v) == rows})


def _write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    """Equal-length columns as CSV, vectors flattened as ``name[i]``."""
    rows = len(next(iter(columns.values())))
    header, flat = [], []
    for name, values in columns.items():
        block = np.asarray(values, dtype=float).reshape(rows, -1)
        header.extend([name] if block.shape[1] == 1 else [f"{name}[{i}]" for i in range(block.shape[1])])
        flat.append(block)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(np.round(np.hstack(flat), 9).tolist())


def plot_run(path: Path, log: dict[str, np.ndarray], *, mass: float | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    time = log["time"]
    figure, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for index, name in enumerate("xyz"):
        axes[index].plot(time, log["com"][:, index], label="CoM")
        axes[index].plot(time, log["com_reference"][:, index], "k--", lw=0.8, label="reference")
        axes[index].set_ylabel(f"{name} [m]")
    momentum = np.linalg.norm(log["angular_momentum"], axis=1)
    axes[3].plot(time, momentum / mass if mass else momentum)
    axes[3].set_ylabel("‖h_ang‖/m [m²/s]" if mass else "‖h_ang‖ [kg m²/s]")
    axes[3].set_xlabel("time [s]")
    axes[0].legend()
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_forces(path: Path, log: dict[str, np.ndarray]) -> bool:
    """Measured against desired contact forces; False if nothing was measured."""
    names = [key.split("/", 1)[1] for key in log if key.startswith("force/")]
    names = [n for n in names if np.isfinite(log[f"force/{n}"]).any()]
    if not names:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    time = log["time"]
    figure, axes = plt.subplots(len(names), 2, figsize=(11, 2.2 * len(names)), sharex=True, squeeze=False)
    for row, name in enumerate(names):
        measured, desired = log[f"force/{name}"], log[f"force_desired/{name}"]
        axes[row, 0].plot(time, measured[:, 2], label="measured")
        axes[row, 0].plot(time, desired[:, 2], "--", label="MPC")
        axes[row, 0].set_ylabel(f"{name} fz [N]")
        axes[row, 1].plot(time, np.linalg.norm(measured[:, :2], axis=1), label="measured")
        axes[row, 1].plot(time, np.linalg.norm(desired[:, :2], axis=1), "--", label="MPC")
        axes[row, 1].set_ylabel(f"{name} |f_xy| [N]")
    axes[0, 0].legend(fontsize=8)
    for axis in axes[-1]:
        axis.set_xlabel("time [s]")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return True


def plot_torques(path: Path, log: dict[str, np.ndarray]) -> bool:
    if "joint_torques" not in log:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(10, 4))
    axis.plot(log["time"], log["joint_torques"], lw=0.8)
    axis.set_xlabel("time [s]")
    axis.set_ylabel("joint torques [N m]")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return True


def write_table(path_stem: Path, columns: dict[str, np.ndarray]) -> None:
    """``<stem>.npz`` and ``<stem>.csv`` of equal-length columns (vectors
    flattened as ``name[i]``)."""
    np.savez_compressed(path_stem.with_suffix(".npz"), **{k.replace("/", "__"): v for k, v in columns.items()})
    if columns:
        _write_csv(path_stem.with_suffix(".csv"), columns)


def plot_stability(path: Path, solves: dict[str, np.ndarray], *, mass: float, title: str = "") -> bool:
    """The paper's Fig. 3 for one run: ``u_n`` and ``ν`` per unit mass and V̇
    at the first knot, per MPC call. False (nothing written) without them."""
    if not all(key in solves for key in ("feedback_force", "nu_force", "lyapunov_rate")):
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    time = solves["time"]
    figure, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    for index, name in enumerate("xyz"):
        axes[0].plot(time, solves["feedback_force"][:, index] / mass, label=name)
        axes[1].plot(time, solves["nu_force"][:, index] / mass, label=name)
    axes[0].set_ylabel("u_n / m [m/s²]")
    axes[1].set_ylabel("ν [m/s²]")
    rate = solves["lyapunov_rate"]
    axes[2].plot(time, rate, "k", lw=0.8)
    axes[2].fill_between(time, 0, rate, where=rate > 0, color="tab:red", alpha=0.4, label="V̇ > 0 (eq. 17 violated)")
    axes[2].axhline(0.0, color="gray", lw=0.5)
    axes[2].set_ylabel("V̇ at the first knot")
    axes[2].set_xlabel("time [s]")
    for axis in axes:
        axis.legend(loc="upper right", fontsize=8)
        axis.grid(alpha=0.3)
    if title:
        axes[0].set_title(title)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return True


def write_run(
    out_dir: Path, result: RunResult, summary: dict[str, Any], *, plots: bool = True, mass: float | None = None,
    title: str = "",
) -> None:
    """Write everything a run produced into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    write_timeseries(out_dir, result.log)
    write_table(out_dir / "mpc_solves", result.mpc_solves)
    np.savez_compressed(out_dir / "solve_times.npz", **{k: np.asarray(v) for k, v in result.solve_times_s.items()})
    if plots and len(result.log.get("time", ())) > 1:
        plot_run(out_dir / "com.png", result.log, mass=mass)
        plot_forces(out_dir / "forces.png", result.log)
        plot_torques(out_dir / "torques.png", result.log)
        if mass is not None:
            plot_stability(out_dir / "stability.png", result.mpc_solves, mass=mass, title=title)
