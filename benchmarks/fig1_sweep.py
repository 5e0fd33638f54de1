"""Sweep of the stable MPC's options on the three Fig. 1 cases.

Each configuration (a set of ``mpc.*`` overrides on top of the stable
defaults) runs cases a, b and c; the nominal is run once per case as the
reference. Results go to ``DIR/sweep.json`` and ``DIR/sweep.csv`` and a table
is printed.

    python benchmarks/fig1_sweep.py --out runs/fig1_sweep [--workers 2]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from layered_locomotion.experiments.common import format_table, run_parallel, write_table
from layered_locomotion.experiments.fig1 import CASES, Fig1Job, run_case

# Each entry: (label, overrides). The stable defaults are stability_knots=horizon,
# norm_bound 0.3, soft constraints with slack weight 1e3, k1 = 0.1, k2 = 0.5.
CONFIGURATIONS: list[tuple[str, tuple[str, ...]]] = [
    ("default (horizon, norm_bound 0.3, soft)", ()),
    ("first step, norm_bound 0.3, soft", ("mpc.stability_knots=first",)),
    ("first step, contraction, soft", ("mpc.stability_knots=first", "mpc.angular_momentum_constraint=contraction")),
    ("first step, no momentum constraint", ("mpc.stability_knots=first", "mpc.angular_momentum_constraint=none")),
    ("first step, hard", ("mpc.stability_knots=first", "mpc.soft_constraints=false")),
    ("first step, slack 1e5", ("mpc.stability_knots=first", "mpc.slack_weight=1e5")),
    ("first step, quadruped gains", ("mpc.stability_knots=first", "mpc.k1=[1,1,10]", "mpc.k2=[1,4,10]")),
    ("horizon, contraction", ("mpc.angular_momentum_constraint=contraction",)),
    ("horizon, hard", ("mpc.soft_constraints=false",)),
    ("horizon, no momentum constraint", ("mpc.angular_momentum_constraint=none",)),
    ("horizon, k1 = k2 = 1", ("mpc.k1=[1,1,1]", "mpc.k2=[1,1,1]")),
    ("horizon, zero contact box", ("mpc.contact_box_lower=[0,0,0]", "mpc.contact_box_upper=[0,0,0]")),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    jobs, labels = [], []
    for case in CASES:
        jobs.append(Fig1Job(case, "nominal"))
        labels.append("nominal (reference)")
    for label, overrides in CONFIGURATIONS:
        for case in CASES:
            jobs.append(Fig1Job(case, "stable", overrides))
            labels.append(label)
    outputs = run_parallel(run_case, jobs, workers=args.workers, label="sweep")
    rows = []
    for label, output in zip(labels, outputs):
        row = dict(output["row"])
        row["configuration"] = label
        rows.append(row)
    write_table(Path(args.out), "sweep", rows, key="runs")
    print(format_table(rows, ["configuration", "case", "variant", "success", "final_com", "max_com_z_error",
                              "max_angular_momentum_norm", "mpc_solve_ms_median", "mpc_failures"]))


if __name__ == "__main__":
    main()
