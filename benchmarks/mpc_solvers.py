"""MPC solvers against IPOPT on the same recorded Fig. 1 problems, in one run.

1. Runs the Fig. 1 closed loop (case a: N = 12, Δ = 0.1 s) with IPOPT for each
   variant, recording every call's parameters and initial guess (a wrapper on
   ``CompiledNlp.solve``) with IPOPT's optimum.
2. Replays the recorded problems with each solver configuration (multipliers
   carried from call to call, as the MPC does) and reports per solver: median
   and p95 solve time [ms], median iterations, relative cost gap to IPOPT's
   optimum (median and max |.|), the largest constraint violation, the largest
   primal difference to IPOPT, failures, and the median speed-up vs IPOPT.
3. ``--closed-loop``: the Fig. 1 experiment (three cases, both variants) with
   the fast solver: success per case and median MPC solve times.

    python benchmarks/mpc_solvers.py [--seconds 10] [--closed-loop] [--fast sqp_rti]

Times are wall-clock on this machine; pin with ``taskset -c 1`` on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from typing import Any

import numpy as np

from layered_locomotion.centroidal import nlp as nlp_module
from layered_locomotion.exceptions import SolverError
from layered_locomotion.experiments.fig1 import CASES, Fig1Job, base_config, run_case

SOLVERS: dict[str, list[str]] = {
    "ipopt": [],
    "sqp_rti": ["mpc.solver=sqp_rti"],  # PIQP, line search
    "sqp_rti_full_step": ["mpc.solver=sqp_rti", "mpc.sqp.line_search=false"],
    "sqp_rti_proxqp": ["mpc.solver=sqp_rti", "mpc.sqp.qp_solver=proxqp"],
    "sqp_rti_osqp": ["mpc.solver=sqp_rti", "mpc.sqp.qp_solver=osqp"],
    "sqp_converged": ["mpc.solver=sqp", "mpc.sqp.max_iterations=30", "mpc.sqp.tolerance=1.0e-7",
                      "mpc.sqp.qp_options={eps_abs: 1.0e-9, eps_rel: 1.0e-9}"],
    "sqpmethod_casadi": ["mpc.solver=sqpmethod",
                         "mpc.solver_options={qpsol: proxqp, print_time: false, print_header: false, "
                         "print_iteration: false, print_status: false, max_iter: 30, "
                         "qpsol_options: {error_on_fail: false}}"],
}


def _stack(variant: str, overrides: list[str], seconds: float):
    from layered_locomotion.config.stack import apply_overrides, config_from_dict
    from layered_locomotion.scheduler import build_stack

    horizon, knot_dt = CASES["a"]
    data = apply_overrides(base_config(variant, horizon, knot_dt), [f"schedule.duration_s={seconds}", *overrides])
    return build_stack(config_from_dict(data))


def record(variant: str, seconds: float) -> list[dict[str, Any]]:
    """IPOPT closed loop; every call's parameters, initial guess and optimum."""
    records: list[dict[str, Any]] = []
    original = nlp_module.CompiledNlp.solve

    def recording(self, parameters, *, initial_x, lam_g=None, lam_x=None):
        result = original(self, parameters, initial_x=initial_x, lam_g=lam_g, lam_x=lam_x)
        records.append({
            "parameters": {k: np.array(v, copy=True) for k, v in parameters.items()},
            "initial_x": np.array(initial_x, copy=True),
            "x": result.x.copy(),
            "cost": result.stats.cost,
            "time_ms": 1e3 * result.stats.solve_time_s,
            "iterations": result.stats.iterations,
        })
        return result

    nlp_module.CompiledNlp.solve = recording
    try:
        _stack(variant, [], seconds).run()
    finally:
        nlp_module.CompiledNlp.solve = original
    return records


def violation(nlp, x: np.ndarray, parameters) -> float:
    import casadi

    problem = nlp.problem
    g = casadi.Function("g", [problem["x"], problem["p"]], [problem["g"]])
    values = np.asarray(g(x, nlp.pack_parameters(parameters))).ravel()
    return float(max(np.max(nlp.lbg - values, initial=0.0), np.max(values - nlp.ubg, initial=0.0)))


def replay(variant: str, overrides: list[str], records: list[dict[str, Any]]) -> dict[str, Any]:
    nlp = _stack(variant, overrides, 1.0).mpc.nlp
    times, iterations, gaps, violations, differences, speedups = [], [], [], [], [], []
    failures = 0
    lam_g = None
    for item in records:
        try:
            result = nlp.solve(item["parameters"], initial_x=item["initial_x"], lam_g=lam_g if nlp.uses_duals else None)
        except SolverError:
            failures += 1
            continue
        lam_g = result.lam_g
        times.append(1e3 * result.stats.solve_time_s)
        iterations.append(result.stats.iterations)
        gaps.append((result.stats.cost - item["cost"]) / abs(item["cost"]))
        violations.append(violation(nlp, result.x, item["parameters"]))
        differences.append(float(np.max(np.abs(result.x - item["x"]))))
        speedups.append(item["time_ms"] / times[-1])
    if not times:
        return {"failures": failures, "solves": len(records)}
    return {
        "solves": len(records),
        "failures": failures,
        "median_ms": float(np.median(times)),
        "p95_ms": float(np.percentile(times, 95)),
        "iterations_median": float(np.median(iterations)),
        "cost_gap_median": float(np.median(gaps)),
        "cost_gap_max_abs": float(np.max(np.abs(gaps))),
        "max_constraint_violation": float(np.max(violations)),
        "max_primal_difference": float(np.max(differences)),
        "speedup_vs_ipopt_median": float(np.median(speedups)),
    }


def closed_loop(solver_overrides: list[str]) -> list[dict[str, Any]]:
    rows = []
    for variant in ("nominal", "stable"):
        for case in CASES:
            began = time.perf_counter()
            row = run_case(Fig1Job(case, variant, tuple(solver_overrides)))["row"]
            rows.append({
                "variant": variant, "case": case, "success": row["success"],
                "mpc_solve_ms_median": row["mpc_solve_ms_median"], "mpc_failures": row["mpc_failures"],
                "wall_s": time.perf_counter() - began,
            })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds recorded per variant")
    parser.add_argument("--solvers", nargs="*", default=list(SOLVERS), choices=list(SOLVERS))
    parser.add_argument("--closed-loop", action="store_true", help="also run the Fig. 1 cases with --fast")
    parser.add_argument("--fast", default="sqp_rti", choices=list(SOLVERS))
    args = parser.parse_args()
    output: dict[str, Any] = {
        "machine": platform.processor() or platform.machine(),
        "load_average": os.getloadavg(),
        "affinity": sorted(os.sched_getaffinity(0)),
    }
    for variant in ("nominal", "stable"):
        records = record(variant, args.seconds)
        ipopt = {"solves": len(records),
                 "recorded_median_ms": float(np.median([r["time_ms"] for r in records])),
                 "recorded_iterations_median": float(np.median([r["iterations"] for r in records]))}
        results = {"ipopt_recorded": ipopt}
        for name in args.solvers:
            results[name] = replay(variant, SOLVERS[name], records)
        base = results.get("ipopt", {}).get("median_ms")
        if base:
            for name in args.solvers:
                if "median_ms" in results[name]:
                    results[name]["ratio_ipopt_median_over_this"] = base / results[name]["median_ms"]
        output[variant] = results
        print(json.dumps({variant: results}, indent=2), flush=True)
    if args.closed_loop:
        output["closed_loop"] = {"solver": args.fast, "rows": closed_loop(SOLVERS[args.fast])}
        print(json.dumps({"closed_loop": output["closed_loop"]}, indent=2), flush=True)
    print(json.dumps(output))


if __name__ == "__main__":
    main()
