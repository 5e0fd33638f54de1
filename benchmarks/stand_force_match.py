"""Static standing: measured MuJoCo contact forces against the MPC's, per foot.

Reads a run directory written by ``layered-locomotion run CONFIG --out DIR``
and prints JSON with, per contact, the largest and median deviation of the
measured ground force from the MPC's force on that contact, as a fraction of
the body weight, for the full vector and for the normal (z) component,
outside a window around the push (``--exclude START END`` [s]) and after
``--settle`` seconds.

    python benchmarks/stand_force_match.py DIR --mass 24.6 [--exclude 4.9 6.5] [--settle 1.0]
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir")
    parser.add_argument("--mass", type=float, required=True, help="robot mass [kg]")
    parser.add_argument("--exclude", type=float, nargs=2, default=(4.9, 6.5), metavar=("START", "END"))
    parser.add_argument("--settle", type=float, default=1.0)
    args = parser.parse_args()
    log = np.load(f"{args.run_dir}/timeseries.npz")
    time = log["time"]
    keep = (time >= args.settle) & ~((time >= args.exclude[0]) & (time <= args.exclude[1]))
    weight = args.mass * 9.81
    report = {}
    for key in log.files:
        if not key.startswith("force__"):
            continue
        name = key.removeprefix("force__")
        measured, desired = log[key][keep], log[f"force_desired__{name}"][keep]
        full = np.linalg.norm(measured - desired, axis=1) / weight
        normal = np.abs(measured[:, 2] - desired[:, 2]) / weight
        report[name] = {
            "full_max": float(np.max(full)), "full_median": float(np.median(full)),
            "normal_max": float(np.max(normal)), "normal_median": float(np.median(normal)),
        }
    report["worst_full_max"] = max(v["full_max"] for v in report.values())
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
