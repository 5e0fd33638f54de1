"""MPC solve time of both variants on the Fig. 1 problem, in one run.

Runs the Fig. 1 closed loop (case a by default: N = 12, Δ = 0.1 s) for each
variant and prints JSON with the median and p95 solve time [ms], the median
IPOPT iteration count, and the stable/nominal ratio of the medians.

    python benchmarks/mpc_solve.py [--case a|b|c] [--seconds 10] [--set-stable KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import platform

import numpy as np

from layered_locomotion.experiments.fig1 import CASES, base_config
from layered_locomotion.scheduler.recorder import Recorder


class TimingRecorder(Recorder):
    """Also keeps the solver statistics of every MPC solution the loop produced."""

    def __init__(self, *, base_dt: float) -> None:
        super().__init__(base_dt=base_dt)
        self.stats = {}

    def record(self, state, plan, mpc, command=None):
        super().record(state, plan, mpc, command)
        if mpc is not None and not mpc.fallback:
            self.stats[mpc.tick] = mpc.stats


def measure(variant: str, case: str, seconds: float, overrides: list[str]) -> dict:
    from layered_locomotion.config.stack import apply_overrides, config_from_dict
    from layered_locomotion.scheduler import build_stack

    horizon, knot_dt = CASES[case]
    data = apply_overrides(base_config(variant, horizon, knot_dt), [f"schedule.duration_s={seconds}", *overrides])
    stack = build_stack(config_from_dict(data))
    recorder = TimingRecorder(base_dt=stack.schedule.base_dt)
    result = stack.run(recorder=recorder)
    times = np.array([s.solve_time_s for s in recorder.stats.values()]) * 1e3
    iterations = np.array([s.iterations for s in recorder.stats.values()])
    return {
        "solves": int(times.size),
        "median_ms": float(np.median(times)),
        "p95_ms": float(np.percentile(times, 95)),
        "iterations_median": float(np.median(iterations)),
        "fallbacks": int(result.fallbacks["mpc"]),
        "variables": int(stack.mpc.nlp.n_x),
        "constraints": int(stack.mpc.nlp.n_g),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--case", default="a", choices=sorted(CASES))
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per variant")
    parser.add_argument("--set-nominal", action="append", default=[])
    parser.add_argument("--set-stable", action="append", default=[])
    args = parser.parse_args()
    results = {
        "case": args.case,
        "machine": platform.processor() or platform.machine(),
        "nominal": measure("nominal", args.case, args.seconds, args.set_nominal),
        "stable": measure("stable", args.case, args.seconds, args.set_stable),
    }
    results["ratio_stable_over_nominal_median"] = results["stable"]["median_ms"] / results["nominal"]["median_ms"]
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
