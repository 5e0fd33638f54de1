"""Writing a run's results: ``summary.json``, the time series and plots.

Time-series format (``timeseries.npz``, and ``timeseries.csv`` with one column
per component): every :class:`~layered_locomotion.scheduler.recorder.Recorder`
column, first axis time; vector columns are flattened in the CSV as
``name[0]``, ``name[1]``, ...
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
    if not log:
        return
    rows = len(log["time"])
    header, columns = [], []
    for name, values in log.items():
        if len(values) != rows:
            continue
        flat = np.asarray(values, dtype=float).reshape(rows, -1)
        if flat.shape[1] == 1:
            header.append(name)
        else:
            header.extend(f"{name}[{i}]" for i in range(flat.shape[1]))
        columns.append(flat)
    table = np.hstack(columns)
    with open(out_dir / "timeseries.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(np.round(table, 9).tolist())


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


def write_run(out_dir: Path, result: RunResult, summary: dict[str, Any], *, plots: bool = True, mass: float | None = None) -> None:
    """Write everything a run produced into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    write_timeseries(out_dir, result.log)
    if plots and len(result.log.get("time", ())) > 1:
        plot_run(out_dir / "com.png", result.log, mass=mass)
