"""A dense dual active-set QP solver (Goldfarb-Idnani) with warm starts.

Solves ``min ½ dᵀHd + gᵀd  s.t.  lba <= A d <= uba`` for a positive definite
``H`` and a few hundred variables, the QPs of the SQP on condensed MPC
problems. Each finite bound is a row ``nᵀd >= b`` (an upper bound ``A_i d <=
u_i`` is ``−A_i d >= −u_i``; equal bounds are an equality).

The method keeps a pair ``(d, u)``: ``d`` minimises the cost on the active
rows taken as equalities, with multipliers ``u >= 0`` on the active
inequalities; it then adds the most violated row, taking partial steps that
drop rows whose multiplier reaches zero (Goldfarb & Idnani, Math. Programming
27, 1983). Only the active rows ever enter a factorisation: with ``L Lᵀ = H``
it keeps ``B = L⁻¹ N`` for the active normals ``N``, so a solve costs one
Cholesky factorisation plus ``O(n q)`` work per active-set change (``q``
active rows), and the many inactive rows (friction cones of unloaded feet,
relaxed boxes) cost one matrix-vector product per iteration.

**Warm start.** The rows active at the previous solve are tried first: the
equality-constrained minimiser on them is computed directly and rows with a
multiplier of the wrong sign are dropped until the pair is valid, then the
method continues as usual. Within an SQP, consecutive QPs share most of
their active set, so a solve is typically one factorisation and a few steps.

Multipliers are returned in CasADi's convention (``H d + g + Aᵀλ = 0``:
positive on an active upper bound, negative on an active lower bound).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotrs, dtrtrs

from layered_locomotion.centroidal.qp_backend import QpBackend, QpResult, QpShape
from layered_locomotion.exceptions import ConfigError

UPPER, LOWER = 1, -1


class ActiveSetQp(QpBackend):
    """Persistent solver for QPs with a fixed number of variables and rows
    (dense data, warm-started from the previous solve's active set).

    Args:
        n, m: variables and rows of ``A``.
        equality: (m,) True where a row's bounds are equal in every QP.
        options: ``feasibility_tolerance`` (largest row violation accepted,
            default 1e-9), ``max_iterations`` (active-set changes, default 10 n),
            ``warm_start`` (default True).
    """

    def __init__(self, *, n: int, m: int, equality: np.ndarray, options: Mapping[str, Any]) -> None:
        known = {"feasibility_tolerance", "max_iterations", "warm_start"}
        for key in options:
            if key not in known:
                raise ConfigError(f"unknown active-set QP setting {key!r} (one of {sorted(known)})",
                                  path=f"mpc.sqp.qp_options.{key}")
        self.n, self.m = n, m
        self.equality = np.asarray(equality, bool)
        self.tolerance = float(options.get("feasibility_tolerance", 1e-9))
        self.max_iterations = int(options.get("max_iterations", 10 * n))
        self.use_warm_start = bool(options.get("warm_start", True))
        self._previous: list[tuple[int, int]] = []  # (row, side) active at the last solution

    name = "active_set"
    dense = True
    warm_start = True

    @classmethod
    def create(cls, shape: QpShape, *, name: str, options: Mapping[str, Any]) -> "ActiveSetQp":
        return cls(n=shape.n, m=shape.m, equality=shape.equality, options=options)

    def _pushed_bounds(self, g: np.ndarray, a: np.ndarray, lba: np.ndarray, uba: np.ndarray) -> list[tuple[int, int]]:
        """Cold start: the rows that bound one variable on the side its cost
        gradient pushes it to (e.g. a penalised slack's ``s >= 0``): active at
        almost every solution, and each costs a step when found one by one."""
        candidates = np.flatnonzero((np.count_nonzero(a, axis=1) == 1) & ~self.equality)
        columns = np.argmax(np.abs(a[candidates]), axis=1)
        push = -g[columns] * a[candidates, columns]  # > 0: the cost pushes A_i d up
        lower = candidates[(push < 0) & np.isfinite(lba[candidates])]
        upper = candidates[(push > 0) & np.isfinite(uba[candidates])]
        return [(int(r), LOWER) for r in lower] + [(int(r), UPPER) for r in upper]

    def reset(self) -> None:
        self._previous = []

    def solve(self, *, h: np.ndarray, g: np.ndarray, a: np.ndarray, lba: np.ndarray, uba: np.ndarray,
              lam_a0: np.ndarray | None = None, factor: np.ndarray | None = None) -> QpResult:
        """Solve; ``factor``: the lower Cholesky factor of ``h`` when known."""
        info = 0
        if factor is None:
            factor, info = dpotrf(h, lower=1, clean=1)
        if info != 0:
            return QpResult(np.zeros(self.n), np.zeros(self.m), False, "hessian_not_positive_definite", 0)
        solver = _GoldfarbIdnani(factor, g, a, lba, uba, self.equality, self.tolerance)
        start = self._previous if self.use_warm_start and self._previous else self._pushed_bounds(g, a, lba, uba)
        status, iterations = solver.run(start, max_iterations=self.max_iterations)
        lam = np.zeros(self.m)
        rows, sides = _split(solver.active)
        lam[rows] = np.where(sides == LOWER, -solver.u, solver.u)
        if status == "solved":
            self._previous = [(row, side) for row, side in solver.active if not self.equality[row]]
        else:
            self._previous = []
        return QpResult(x=solver.d, lam_a=lam, success=status == "solved", status=status, iterations=iterations)


def _split(rows: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """``(row, side)`` pairs as an array of rows and one of sides."""
    pairs = np.array(rows, dtype=np.intp).reshape(-1, 2)
    return pairs[:, 0], pairs[:, 1]


class _GoldfarbIdnani:
    """One solve. Rows are ``(row, side)``: side ``LOWER`` is ``A_i d >= l_i``
    (normal ``A_i``), side ``UPPER`` is ``A_i d <= u_i`` (normal ``−A_i``)."""

    def __init__(self, factor, g, a, lba, uba, equality, tolerance) -> None:
        self.factor = factor
        self.a, self.lba, self.uba = a, lba, uba
        self.equality = equality
        self.tolerance = tolerance
        self.g = g
        n = len(g)
        self.active: list[tuple[int, int]] = []
        self.u = np.zeros(0)
        self.columns = np.zeros((n, 0))  # B = L⁻¹ N
        self._gram = np.zeros((0, 0))  # Cholesky factor of BᵀB
        self._hinv_g = dpotrs(factor, g, lower=1)[0]
        self.d = -self._hinv_g  # the unconstrained minimiser

    # ---------------------------------------------------------------- algebra

    def _normal(self, row: int, side: int) -> np.ndarray:
        return self.a[row] if side == LOWER else -self.a[row]

    def _bound(self, row: int, side: int) -> float:
        return self.lba[row] if side == LOWER else -self.uba[row]

    def _lower_solve(self, vector: np.ndarray) -> np.ndarray:
        return dtrtrs(self.factor, vector, lower=1)[0]

    def _upper_solve(self, vector: np.ndarray) -> np.ndarray:
        return dtrtrs(self.factor, vector, lower=1, trans=1)[0]

    def _directions(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Primal direction ``z`` (the step along the new normal, projected
        onto the active rows' null space), the active multipliers' rate ``r``
        and the curvature ``nᵀz`` along it (0 when the normal depends on the
        active ones)."""
        if self.columns.shape[1] == 0:
            projected, r = v, np.zeros(0)
        else:
            r = dpotrs(self._gram, self.columns.T @ v, lower=1)[0]
            projected = v - self.columns @ r
        curvature = float(projected @ projected)
        if curvature <= 1e-10 * float(v @ v):
            curvature = 0.0
        return self._upper_solve(projected), r, curvature

    def _refactor(self) -> bool:
        """Factor ``BᵀB``; False if the active normals are (nearly) dependent."""
        if self.columns.shape[1] == 0:
            self._gram = np.zeros((0, 0))
            return True
        gram = self.columns.T @ self.columns
        factor, info = dpotrf(gram, lower=1, clean=1)
        if info != 0:
            return False
        # Pivot² = the part of a column orthogonal to the ones before it.
        if np.any(np.diag(factor) ** 2 <= 1e-10 * np.diag(gram)):
            return False
        self._gram = factor
        return True

    def _drop(self, index: int) -> None:
        del self.active[index]
        self.u = np.delete(self.u, index)
        self.columns = np.delete(self.columns, index, axis=1)
        self._refactor()

    def _violations(self) -> tuple[np.ndarray, np.ndarray]:
        ad = self.a @ self.d
        return self.lba - ad, ad - self.uba  # > 0: violated

    # ---------------------------------------------------------------- warm start

    def _equality_minimiser(self, rows: list[tuple[int, int]]) -> bool:
        """Set ``d, u`` to the minimiser with ``rows`` active; False if the
        rows are dependent."""
        if not rows:
            self.active, self.u = [], np.zeros(0)
            self.columns = np.zeros((len(self.d), 0))
            self._refactor()
            self.d = -self._hinv_g
            return True
        indices, sides = _split(rows)
        upper = sides == UPPER
        normals = self.a[indices].T * np.where(upper, -1.0, 1.0)
        bounds = np.where(upper, -self.uba[indices], self.lba[indices])
        self.columns = self._lower_solve(normals)
        if not self._refactor():
            self.columns = np.zeros((len(self.d), 0))
            self._refactor()
            return False
        # d = H⁻¹(N u − g) with Nᵀ d = b  ⇒  (NᵀH⁻¹N) u = b + NᵀH⁻¹g.
        u = dpotrs(self._gram, bounds + normals.T @ self._hinv_g, lower=1)[0]
        if not np.all(np.isfinite(u)):
            return False
        self.active, self.u = list(rows), u
        self.d = self._upper_solve(self.columns @ u) - self._hinv_g
        return True

    def _warm_start(self, rows: list[tuple[int, int]]) -> None:
        equalities = [(int(r), LOWER) for r in np.flatnonzero(self.equality)]
        candidates = equalities + [(r, s) for r, s in rows if not self.equality[r]]
        while True:
            if not self._equality_minimiser(candidates):
                candidates = equalities
                if not self._equality_minimiser(candidates):
                    raise np.linalg.LinAlgError("dependent equality rows")
                return
            wrong = ~self.equality[_split(self.active)[0]] & (self.u < 0)
            if not np.any(wrong):
                return
            # Drop every row of the wrong sign at once (each one found later
            # would cost a factorisation); the loop repeats if new ones appear.
            candidates = [c for c, bad in zip(self.active, wrong) if not bad]

    # ---------------------------------------------------------------- main loop

    def run(self, start: list[tuple[int, int]], *, max_iterations: int) -> tuple[str, int]:
        try:
            self._warm_start(start)
        except np.linalg.LinAlgError:
            return "dependent_equalities", 0
        iterations = 0
        while iterations < max_iterations:
            below, above = self._violations()
            worst_below, worst_above = int(np.argmax(below)), int(np.argmax(above))
            if max(below[worst_below], above[worst_above]) <= self.tolerance:
                return "solved", iterations
            if below[worst_below] >= above[worst_above]:
                row, side = worst_below, LOWER
            else:
                row, side = worst_above, UPPER
            if (row, side) in self.active:  # active yet violated: numerical trouble
                return "stalled", iterations
            normal = self._normal(row, side)
            v = self._lower_solve(normal)
            u_new = 0.0
            while True:
                iterations += 1
                z, r, curvature = self._directions(v)
                slack = normal @ self.d - self._bound(row, side)  # < 0 while violated
                full = -slack / curvature if curvature > 0 else np.inf
                partial, blocking = np.inf, -1
                for index, ((active_row, _), rate) in enumerate(zip(self.active, r)):
                    if rate > 1e-14 and not self.equality[active_row]:
                        ratio = self.u[index] / rate
                        if ratio < partial:
                            partial, blocking = ratio, index
                step = min(full, partial)
                if not np.isfinite(step):
                    return "infeasible", iterations
                self.u = self.u - step * r
                u_new += step
                if np.isfinite(full) and full <= partial:
                    self.d = self.d + step * z
                    self.active.append((row, side))
                    self.u = np.append(self.u, u_new)
                    self.columns = np.column_stack([self.columns, v])
                    if not self._refactor():
                        return "dependent_rows", iterations
                    break
                if curvature > 0:
                    self.d = self.d + step * z
                self._drop(blocking)
                if iterations >= max_iterations:
                    return "iteration_limit", iterations
        return "iteration_limit", iterations
