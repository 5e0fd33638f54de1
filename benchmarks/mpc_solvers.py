"""MPC solvers against IPOPT on the same recorded problems, in one run.

1. Records the MPC's inputs (measured state, plan, time) of four closed
   loops: the trot stack (configs/aliengo_trot.yaml, stable; and
   configs/aliengo_table1.yaml with the nominal MPC), with the MPC at
   ``--trot-rate`` Hz for ``--trot-seconds``, and the Fig. 1 stacks
   (configs/fig1_stable.yaml, configs/fig1_nominal.yaml) for ``--fig1-seconds``.
2. Replays each sequence through every solver path, each with a fresh MPC
   that warm-starts from its own previous solution as in closed loop (the
   parameters, θ̂ included, depend only on the recorded states, so every
   solver sees the same problems).
3. Reports per problem set and solver: median and p99 solve time [ms]
   (solver only), ``converged_fraction`` (the solver converged and every
   constraint holds to ``mpc.feasibility_tolerance``), ``max_violation``
   (largest constraint residual, problem units), ``cost_gap_rel_max`` and
   ``_p99`` (relative to IPOPT's optimum on the knot formulation; over the
   problems both solved), iterations, ``lyapunov_violated_fraction`` (share of
   calls whose applied solution has V̇ > 1e-6 at the first knot).

    taskset -c 1 python benchmarks/mpc_solvers.py --json mpc_solvers.json

Times are wall-clock: pin to one core on a quiet machine; compare within one run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from typing import Any

import numpy as np

from layered_locomotion.centroidal import mpc_base
from layered_locomotion.config import load_config
from layered_locomotion.exceptions import SolverError
from layered_locomotion.scheduler import build_stack
from layered_locomotion.scheduler.loop import build_layer

# Every SQP option the paths differ in is set, whatever the recorded config says.
FAST = ["mpc.formulation=condensed", "mpc.sqp.qp_solver=active_set", "mpc.sqp.hessian=exact", "mpc.sqp.tolerance=1e-3"]
SOLVERS: dict[str, list[str]] = {
    "ipopt": ["mpc.solver=ipopt", "mpc.formulation=knots"],
    "ipopt_condensed": ["mpc.solver=ipopt", "mpc.formulation=condensed"],
    "sqp_rti_piqp_knots": ["mpc.solver=sqp_rti", "mpc.formulation=knots", "mpc.sqp.qp_solver=piqp",
                           "mpc.sqp.hessian=gauss_newton", "mpc.sqp.tolerance=1e-6", "mpc.sqp.max_iterations=1"],
    "sqp_dense": [*FAST, "mpc.solver=sqp", "mpc.sqp.max_iterations=20"],
    "sqp_dense_3": [*FAST, "mpc.solver=sqp", "mpc.sqp.max_iterations=3"],
    "sqp_dense_3_no_restore": [*FAST, "mpc.solver=sqp", "mpc.sqp.max_iterations=3", "mpc.sqp.restore_feasibility=false"],
    "sqp_rti_dense": [*FAST, "mpc.solver=sqp_rti", "mpc.sqp.max_iterations=1"],
}
DEFAULT_FAST_SOLVER = "sqp_dense"


def problem_sets(args) -> dict[str, tuple[str, list[str]]]:
    trot = [f"schedule.duration_s={args.trot_seconds}", f"schedule.rates.mpc={args.trot_rate}"]
    fig1 = [f"schedule.duration_s={args.fig1_seconds}"]
    return {
        "trot_stable": ("configs/aliengo_trot.yaml", trot),
        "trot_nominal": ("configs/aliengo_table1.yaml", [*trot, "mpc.kind=nominal"]),
        "fig1_stable": ("configs/fig1_stable.yaml", fig1),
        "fig1_nominal": ("configs/fig1_nominal.yaml", fig1),
    }


def record(config_path: str, overrides: list[str]) -> list[tuple]:
    """The closed loop's MPC inputs, in call order."""
    calls: list[tuple] = []
    original = mpc_base.OcpMpc.solve

    def recording(self, state, plan, *, tick, time):
        calls.append((state, plan, tick, time))
        return original(self, state, plan, tick=tick, time=time)

    mpc_base.OcpMpc.solve = recording
    try:
        # In this process: a config's MPC worker (schedule.parallel) would solve out of reach of
        # the recording. The run is the same (the parallel run is the serial one with its delay).
        build_stack(load_config(config_path, overrides=[*overrides, "schedule.parallel=[]"])).run()
    finally:
        mpc_base.OcpMpc.solve = original
    return calls


def replay(config_path: str, overrides: list[str], calls: list[tuple]) -> dict[str, Any]:
    mpc = build_layer(load_config(config_path, overrides=overrides), "mpc")
    mpc.reset(initial_state=calls[0][0])
    rows = []
    for state, plan, tick, now in calls:
        try:
            solution = mpc.solve(state, plan, tick=tick, time=now)
            stats = solution.stats
            rows.append((stats.solve_time_s * 1e3, stats.success, stats.max_violation, stats.cost, stats.iterations,
                         solution.diagnostics["lyapunov_rate"]))
        except SolverError:
            rows.append((np.nan, False, np.nan, np.nan, 0, np.nan))
    return {"mpc": mpc, "rows": np.array(rows, dtype=float)}


def summarise(rows: np.ndarray, reference: np.ndarray | None) -> dict[str, Any]:
    times, success, violation, cost, iterations, lyapunov_rate = rows.T
    solved = np.isfinite(times)
    out: dict[str, Any] = {
        "median_ms": float(np.median(times[solved])) if solved.any() else None,
        "p99_ms": float(np.percentile(times[solved], 99)) if solved.any() else None,
        "converged_fraction": float(np.mean(success > 0.5)),
        "failures": int(np.sum(~solved)),
        "max_violation": float(np.nanmax(violation)) if solved.any() else None,
        "iterations_median": float(np.median(iterations[solved])) if solved.any() else None,
        # eq. 17 at the first knot on the applied solution (every variant, as logged in closed loop)
        "lyapunov_violated_fraction": float(np.mean(lyapunov_rate[solved] > 1e-6)) if solved.any() else None,
    }
    if reference is not None:
        both = solved & np.isfinite(reference)
        gap = np.abs(cost[both] - reference[both]) / np.maximum(np.abs(reference[both]), 1e-9)
        out["cost_gap_rel_max"] = float(np.max(gap)) if gap.size else None
        out["cost_gap_rel_p99"] = float(np.percentile(gap, 99)) if gap.size else None
        out["within_targets_fraction"] = float(np.mean(
            (success[both] > 0.5) & (violation[both] <= 1e-5) & (gap <= 1e-3)
        )) if gap.size else None
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", help="write the results to this file")
    parser.add_argument("--trot-seconds", type=float, default=3.0)
    parser.add_argument("--trot-rate", type=int, default=100, help="MPC rate of the recorded trot [Hz]")
    parser.add_argument("--fig1-seconds", type=float, default=10.0)
    parser.add_argument("--solvers", nargs="*", default=list(SOLVERS), choices=list(SOLVERS))
    parser.add_argument("--problems", nargs="*", default=None, help="problem sets (default: all four)")
    args = parser.parse_args()
    if "ipopt" not in args.solvers:
        args.solvers.insert(0, "ipopt")
    output: dict[str, Any] = {
        "default_fast_solver": DEFAULT_FAST_SOLVER,
        "machine": platform.processor() or platform.machine(),
        "affinity": sorted(os.sched_getaffinity(0)),
        "load_average_start": os.getloadavg(),
        "solver_overrides": {name: SOLVERS[name] for name in args.solvers},
        "problems": {},
    }
    for name, (config_path, overrides) in problem_sets(args).items():
        if args.problems and name not in args.problems:
            continue
        began = time.perf_counter()
        calls = record(config_path, overrides)
        print(f"{name}: recorded {len(calls)} problems in {time.perf_counter() - began:.0f} s", flush=True)
        entry: dict[str, Any] = {"config": config_path, "overrides": overrides, "problems": len(calls), "solvers": {}}
        reference = None
        for solver in args.solvers:
            result = replay(config_path, [*overrides, *SOLVERS[solver]], calls)
            rows = result["rows"]
            if solver == "ipopt":
                reference = rows[:, 3]
            if solver == DEFAULT_FAST_SOLVER or "variables" not in entry:
                entry["variables"] = result["mpc"].nlp.n_x
                entry["constraints"] = result["mpc"].nlp.n_g
            entry.setdefault("sizes", {})[solver] = {"variables": result["mpc"].nlp.n_x, "constraints": result["mpc"].nlp.n_g}
            entry["solvers"][solver] = summarise(rows, None if solver == "ipopt" else reference)
            summary = entry["solvers"][solver]
            print(f"  {solver:20s} median {summary['median_ms']:8.2f} ms  p99 {summary['p99_ms']:8.2f} ms  "
                  f"converged {summary['converged_fraction']:.3f}  max violation {summary['max_violation']:.1e}  "
                  f"cost gap max {summary.get('cost_gap_rel_max') or 0:.1e}  "
                  f"V̇ > 0 {summary['lyapunov_violated_fraction']:.3f}", flush=True)
        output["problems"][name] = entry
    output["load_average_end"] = os.getloadavg()
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(output, handle, indent=2)
    print(json.dumps(output))


if __name__ == "__main__":
    main()
