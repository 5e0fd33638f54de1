"""Writing a run's results: ``summary.json``, the time series and plots.

Time-series format (``timeseries.npz``, and ``timeseries.csv`` with one column
per component): every :class:`~layered_locomotion.scheduler.recorder.Recorder`
column, first axis time; vector columns are flattened in the CSV as
``name[0]``, ``name[1]``, ... In the npz, ``/`` in names becomes ``__``.
``solve_times.npz`` holds each layer's step durations [s] in call order.

``mpc_solves.npz`` and ``mpc_solves.csv``: one row per MPC call (residuals,
convergence, eq. 17's quantities; :mod:`~layered_locomotion.scheduler.mpc_solves`).

Plots, each titled with the run's ``title`` (the CLI's: config file name and
MPC variant): ``com.png`` (CoM against its reference, angular momentum),
``forces.png`` (per contact: measured ground force against the MPC's over the
whole run, when the backend measures forces) and ``forces_window.png`` (the
same over the last few gait periods, measured stance shaded; see
:func:`gait_window`), ``torques.png`` (joint torques when commanded, one panel
per limb with the joint names; :mod:`~layered_locomotion.robots.limbs`),
``stability.png`` (the paper's Fig. 3: ``u_n/m``, ``ν`` and V̇ at the first
knot over time, for any MPC that reports them).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from layered_locomotion.scheduler import RunResult

if TYPE_CHECKING:
    from layered_locomotion.robots.limbs import JointGroup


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


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(figure, path: Path, *, title: str, dpi: int) -> None:
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=dpi)
    _pyplot().close(figure)


def plot_run(path: Path, log: dict[str, np.ndarray], *, mass: float | None = None, title: str = "") -> None:
    plt = _pyplot()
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
    _finish(figure, path, title=title, dpi=110)


class TimeWindow(NamedTuple):
    """A span of a run [s] and what it is, for a plot's title."""

    start: float
    stop: float
    label: str


def gait_period(log: dict[str, np.ndarray], *, min_flight_s: float = 0.02) -> float | None:
    """The median time between touchdowns of the same contact [s], from the
    measured ``active/<name>`` columns; None without two touchdowns of one
    contact. A touchdown counts after at least ``min_flight_s`` [s] in the air
    (a foot bouncing for a tick is not a step)."""
    time = log["time"]
    periods: list[float] = []
    for key in (k for k in log if k.startswith("active/")):
        active = np.asarray(log[key], dtype=bool)
        changes = np.flatnonzero(active[1:] != active[:-1]) + 1  # first row of each new run
        touchdowns = [
            time[index] for previous, index in zip(np.r_[0, changes[:-1]], changes)
            if active[index] and index > 0 and time[index] - time[previous] >= min_flight_s
        ]
        periods.extend(np.diff(touchdowns).tolist())
    return float(np.median(periods)) if periods else None


def gait_window(log: dict[str, np.ndarray], *, periods: int = 3, fallback_s: float = 2.0) -> TimeWindow:
    """The end of the run: the last ``periods`` gait periods (:func:`gait_period`),
    or the last ``fallback_s`` [s] when the contacts do not step."""
    time = log["time"]
    period = gait_period(log)
    if period is None:
        length, label = fallback_s, f"last {fallback_s:g} s"
    else:
        length, label = periods * period, f"last {periods} gait periods ({periods * period:.2g} s)"
    return TimeWindow(max(float(time[0]), float(time[-1]) - length), float(time[-1]), label)


def _force_names(log: dict[str, np.ndarray]) -> list[str]:
    names = [key.split("/", 1)[1] for key in log if key.startswith("force/")]
    return [n for n in names if np.isfinite(log[f"force/{n}"]).any()]


def plot_forces(path: Path, log: dict[str, np.ndarray], *, title: str = "", window: TimeWindow | None = None) -> bool:
    """Measured against desired contact forces per contact (fz, |f_xy|), over
    the whole run or over ``window`` (with the measured stance shaded); False
    if nothing was measured."""
    names = _force_names(log)
    if not names:
        return False
    plt = _pyplot()
    time = log["time"]
    rows = slice(None) if window is None else (time >= window.start) & (time <= window.stop)
    time = time[rows]
    figure, axes = plt.subplots(len(names), 2, figsize=(11, 2.2 * len(names)), sharex=True, squeeze=False)
    for row, name in enumerate(names):
        measured, desired = log[f"force/{name}"][rows], log[f"force_desired/{name}"][rows]
        axes[row, 0].plot(time, measured[:, 2], lw=1.0, label="measured")
        axes[row, 0].plot(time, desired[:, 2], "--", lw=1.0, label="MPC")
        axes[row, 0].set_ylabel(f"{name} fz [N]")
        axes[row, 1].plot(time, np.linalg.norm(measured[:, :2], axis=1), lw=1.0, label="measured")
        axes[row, 1].plot(time, np.linalg.norm(desired[:, :2], axis=1), "--", lw=1.0, label="MPC")
        axes[row, 1].set_ylabel(f"{name} |f_xy| [N]")
        if window is not None and f"active/{name}" in log:
            stance = np.asarray(log[f"active/{name}"][rows], dtype=float)
            for axis in axes[row]:
                axis.fill_between(time, 0, 1, where=stance > 0, transform=axis.get_xaxis_transform(),
                                  color="0.85", lw=0, label="stance (measured)")
        for axis in axes[row]:
            axis.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper right")
    axes[0, 0].set_title("whole run" if window is None else window.label, fontsize=9, loc="left")
    for axis in axes[-1]:
        axis.set_xlabel("time [s]")
    if window is not None:
        axes[-1, 0].set_xlim(window.start, window.stop)
    _finish(figure, path, title=title, dpi=100)
    return True


def torque_groups(width: int, joint_groups: Sequence[JointGroup] = ()) -> list[tuple[str, list[tuple[int, str]]]]:
    """Panels of the torque plot: ``(title, [(column, joint name), ...])`` per
    limb of ``joint_groups``; without them (or if they do not cover the
    ``width`` columns), one panel of ``joint i`` columns."""
    covered = sorted(index for group in joint_groups for index in group.indices)
    if joint_groups and covered == list(range(width)):
        return [(group.name, list(zip(group.indices, group.joints))) for group in joint_groups]
    return [("joints", [(index, f"joint {index}") for index in range(width)])]


def plot_torques(
    path: Path, log: dict[str, np.ndarray], *, joint_groups: Sequence[JointGroup] = (), title: str = ""
) -> bool:
    """Commanded joint torques, one panel per limb (:func:`torque_groups`);
    False (nothing written) without torques."""
    if "joint_torques" not in log:
        return False
    plt = _pyplot()
    torques = log["joint_torques"]
    panels = torque_groups(torques.shape[1], joint_groups)
    columns = 1 if len(panels) == 1 else 2
    rows = -(-len(panels) // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(8 * columns, 2.6 * rows + 0.6), sharex=True, squeeze=False)
    for axis, (name, joints) in zip(axes.flat, panels):
        colours = plt.get_cmap("tab10" if len(joints) <= 10 else "tab20")
        for number, (column, joint) in enumerate(joints):
            axis.plot(log["time"], torques[:, column], lw=0.8, color=colours(number % colours.N), label=joint)
        axis.set_title(name, fontsize=9, loc="left")
        axis.set_ylabel("τ [N m]")
        axis.grid(alpha=0.3)
        # Beside the panel: inside, the names would hide the curves.
        axis.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), ncol=1 if len(joints) <= 12 else 2)
    for axis in axes.flat[len(panels):]:
        axis.set_visible(False)
    for column in range(columns):  # the lowest panel of each column gets the time axis
        lowest = axes[min(rows, (len(panels) - column + columns - 1) // columns) - 1, column]
        lowest.set_xlabel("time [s]")
        lowest.xaxis.set_tick_params(labelbottom=True)
    _finish(figure, path, title=title, dpi=100)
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
    plt = _pyplot()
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
    _finish(figure, path, title=title, dpi=100)
    return True


def write_run(
    out_dir: Path, result: RunResult, summary: dict[str, Any], *, plots: bool = True, mass: float | None = None,
    title: str = "", joint_groups: Sequence[JointGroup] = (),
) -> None:
    """Write everything a run produced into ``out_dir``.

    Args:
        mass: the robot's mass [kg], for the per-unit-mass plots.
        title: every plot's title, e.g. ``"aliengo_trot.yaml — stable"``.
        joint_groups: the robot's limbs, for the torque plot's panels.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    write_timeseries(out_dir, result.log)
    write_table(out_dir / "mpc_solves", result.mpc_solves)
    np.savez_compressed(out_dir / "solve_times.npz", **{k: np.asarray(v) for k, v in result.solve_times_s.items()})
    if plots and len(result.log.get("time", ())) > 1:
        log = result.log
        plot_run(out_dir / "com.png", log, mass=mass, title=title)
        if plot_forces(out_dir / "forces.png", log, title=title):
            plot_forces(out_dir / "forces_window.png", log, title=title, window=gait_window(log))
        plot_torques(out_dir / "torques.png", log, joint_groups=joint_groups, title=title)
        if mass is not None:
            plot_stability(out_dir / "stability.png", result.mpc_solves, mass=mass, title=title)
