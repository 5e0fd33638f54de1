"""What every MPC solve of a run reported: its residuals and the stability
quantities of eq. 17, one row per solve, and their summary.

Columns (``RunResult.mpc_solves``; ``mpc_solves.npz``/``.csv`` in a run
directory): ``time`` [s], ``success`` (converged to the stated tolerance),
``fallback`` (the shifted previous solution was applied), ``iterations``,
``max_violation`` and ``violation/<family>`` (problem units), and every
numeric diagnostic of the solution as ``<key>`` (e.g. ``lyapunov_rate``,
``feedback_force`` [N], ``nu_force`` [N], ``theta_hat`` [N], slacks).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from layered_locomotion.messages import MpcSolution

LYAPUNOV_TOLERANCE = 1e-6
"""V̇ at the first knot counts as satisfied at or below this."""


class MpcSolveLog:
    """Collects one row per MPC call."""

    def __init__(self) -> None:
        self._rows: list[dict[str, Any]] = []

    def record(self, solution: MpcSolution, *, time: float) -> None:
        stats = solution.stats
        row: dict[str, Any] = {
            "time": time,
            "success": bool(stats.success),
            "fallback": bool(solution.fallback),
            "iterations": stats.iterations,
            "max_violation": stats.max_violation if stats.violations else np.nan,
            "tolerance": stats.tolerance,
        }
        for family, value in stats.violations.items():
            row[f"violation/{family}"] = value
        if not solution.fallback:
            for key, value in solution.diagnostics.items():
                if np.ndim(value) <= 1 and np.issubdtype(np.asarray(value).dtype, np.number):
                    row[key] = value
        self._rows.append(row)

    def __len__(self) -> int:
        return len(self._rows)

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows as arrays (NaN where a row lacks a column)."""
        keys = list(dict.fromkeys(key for row in self._rows for key in row))
        out: dict[str, np.ndarray] = {}
        for key in keys:
            shape = next(np.shape(row[key]) for row in self._rows if key in row)
            out[key] = np.array([
                np.asarray(row[key], dtype=float) if key in row else np.full(shape, np.nan) for row in self._rows
            ])
        return out


def constraint_summary(solves: dict[str, np.ndarray]) -> dict[str, Any]:
    """``summary.json``'s ``mpc_constraints`` block.

    ``solves``: MPC calls (fallbacks included); ``converged_fraction``: share
    of calls that converged to tolerance; ``max_violation``: the largest
    residual over the calls that returned a solution; ``lyapunov_decrease_max``
    and ``lyapunov_satisfied_fraction``: V̇ of eq. 17 at the first knot
    (share ≤ :data:`LYAPUNOV_TOLERANCE`), over the calls that returned a
    solution; ``slack_max``: the largest stability slack (stable MPC).
    """
    count = len(solves.get("time", ()))
    if count == 0:
        return {"solves": 0}
    solved = solves["fallback"] < 0.5
    rates = solves.get("lyapunov_rate", np.full(count, np.nan))[solved]
    rates = rates[np.isfinite(rates)]
    slack_columns = [key for key in solves if key.startswith("slack_")]
    slack = max((float(np.nanmax(solves[key][solved])) for key in slack_columns if np.any(solved)), default=None)
    violations = solves["max_violation"][solved]
    return {
        "solves": count,
        "converged_fraction": float(np.mean(solves["success"] > 0.5)),
        "fallbacks": int(np.sum(~solved)),
        "max_violation": float(np.nanmax(violations)) if np.any(np.isfinite(violations)) else None,
        "tolerance": float(np.nanmax(solves["tolerance"])) if np.any(np.isfinite(solves["tolerance"])) else None,
        "lyapunov_decrease_max": float(np.max(rates)) if rates.size else None,
        "lyapunov_satisfied_fraction": float(np.mean(rates <= LYAPUNOV_TOLERANCE)) if rates.size else None,
        "slack_max": slack,
    }
