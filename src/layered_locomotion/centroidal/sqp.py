"""Sequential quadratic programming with a real-time-iteration mode.

Each iteration builds a QP at the current primal/dual point ``(x, λ)``::

    min_dx  ½ dxᵀ H dx + ∇f(x)ᵀ dx
    s.t.    lbg − g(x) <= J(x) dx <= ubg − g(x)

``H`` is the Gauss-Newton Hessian of the least-squares cost (plus the exact
Hessian of its other terms and a small proximal ``ρ I``), or with
``hessian: exact`` also the constraints' curvature: the exact Lagrangian
Hessian on the sparse path, the multiplier-weighted curvature of the
nonlinear rows made positive definite on the dense path
(:mod:`~layered_locomotion.centroidal.dense_qp`).

The QP solver is a :class:`~layered_locomotion.centroidal.qp_backend.QpBackend`
chosen by name (``qp_solver``); its declared capabilities pick one of two
ways to form the QP:

* sparse (``piqp``, ``casadi.conic`` plugins): CasADi Functions give the
  sparse QP data; a ``structured`` backend (``hpipm``) gets the stage-wise layout found by
  :mod:`~layered_locomotion.centroidal.ocp_structure` (cost terms coupling
  consecutive stages are lifted into copies);
* ``dense`` (``active_set``): for condensed problems, the QP data as dense NumPy
  arrays and the package's dual active-set solver
  (:mod:`~layered_locomotion.centroidal.active_set_qp`), warm-started.

Steps are globalised by backtracking on an ℓ1 merit function, with a
second-order correction tried when the full step fails. Stopping: status
``converged`` when the step ``‖dx‖∞`` is below ``tolerance`` and the largest
violation below the feasibility tolerance, or (dense path) when a
linearisation finds the KKT conditions met with the last QP's multipliers
(``stationarity_tolerance``); ``iteration_budget`` when
``max_iterations`` is reached (always, in real-time-iteration mode, unless
that one step already converged). A QP failure or a non-finite value raises
:class:`~layered_locomotion.exceptions.SolverError`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Mapping

import casadi
import numpy as np

from layered_locomotion.centroidal.dense_qp import Convexifier, DenseLinearization
from layered_locomotion.centroidal.ocp_structure import OcpStructure, detect_structure
from layered_locomotion.centroidal.qp_backend import QpBackend, QpShape, StageDims, qp_backend
from layered_locomotion.exceptions import ConfigError, SolverError

if TYPE_CHECKING:
    from layered_locomotion.centroidal.nlp import LeastSquares

ARMIJO = 1e-4
"""Sufficient-decrease fraction of the line search."""


@dataclass
class SqpSettings:
    """Options of :class:`SqpSolver` (see ``SqpOptionsConfig`` for their meaning)."""

    max_iterations: int = 1
    tolerance: float = 1e-6
    hessian: str = "gauss_newton"
    regularization: float = 1e-6
    qp_solver: str = "piqp"
    qp_options: dict[str, Any] = field(default_factory=dict)
    require_convergence: bool = False
    jit: bool = False
    line_search: bool = True
    line_search_backtracks: int = 6
    restore_feasibility: bool = True
    stationarity_tolerance: float = 1e-6


@dataclass
class SqpOutput:
    """Result of one :meth:`SqpSolver.solve`: primal, multipliers of ``g``,
    cost, iterations used, status, the largest constraint violation and the
    smallest step fraction the line search took (1: full steps)."""

    x: np.ndarray
    lam_g: np.ndarray
    cost: float
    iterations: int
    status: str
    violation: float
    step_length: float = 1.0


class SqpSolver:
    """SQP / RTI solver of ``min f(x, p) s.t. lbg <= g(x, p) <= ubg``.

    Args:
        name: problem name (reported in errors).
        problem: ``{"x", "p", "f", "g"}`` CasADi SX expressions.
        lbg, ubg: constraint bounds.
        settings: solver options.
        states: for each stage, the indices of its states in ``x`` (needed by
            the structured QP solvers; ignored by the others).
    """

    def __init__(
        self,
        *,
        name: str,
        problem: Mapping[str, casadi.SX],
        lbg: np.ndarray,
        ubg: np.ndarray,
        settings: SqpSettings,
        states: list[np.ndarray] | None = None,
        least_squares: "LeastSquares | None" = None,
        feasibility_tolerance: float = 1e-6,
        quadratic_forms: Mapping[int, tuple[casadi.SX, np.ndarray]] | None = None,
    ) -> None:
        self.name = name
        self.settings = settings
        self.feasibility_tolerance = feasibility_tolerance
        x, p, f, g = problem["x"], problem["p"], problem["f"], problem["g"]
        self.n_x, self.n_g = x.shape[0], g.shape[0]
        self.lbg = np.asarray(lbg, float)
        self.ubg = np.asarray(ubg, float)
        if settings.hessian not in ("gauss_newton", "exact"):
            raise ConfigError(f"unknown Hessian {settings.hessian!r} (gauss_newton, exact)", path="mpc.sqp.hessian")
        self._dense: DenseLinearization | None = None
        self._data = None  # the dense path's last linearisation
        self._factor: np.ndarray | None = None
        self._convexify = Convexifier()
        backend = qp_backend(settings.qp_solver)
        self._qp: QpBackend
        if backend.dense:
            if least_squares is None:
                raise ConfigError(f"QP solver {settings.qp_solver!r} needs a least-squares cost", path="mpc.sqp.qp_solver")
            self._dense = DenseLinearization(
                name=name, x=x, p=p, residual=least_squares.residual, weights=least_squares.weights,
                other=least_squares.other, g=g, regularization=settings.regularization,
                constraint_curvature=settings.hessian == "exact", quadratic_forms=quadratic_forms,
            )
            layout = _identity_layout(self.n_x, self.n_g)
            self.layout = layout
            self._qp_lower, self._qp_upper = layout.bounds(self.lbg, self.ubg)
            shape = QpShape(n=self.n_x, m=self.n_g, equality=self._qp_lower == self._qp_upper)
            self._qp = backend.create(shape, name=name, options=settings.qp_options)
            self._lam_qp = np.zeros(layout.n_rows)
            return
        options: dict[str, Any] = {"cse": True}
        if settings.jit:
            options = {**options, "jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"], "verbose": False}}
        try:
            self._cost_constraints = casadi.Function(f"{name}_fg", [x, p], [f, g], options)
        except RuntimeError as error:
            raise ConfigError(f"cannot compile the SQP functions: {error}", path="mpc.sqp.jit") from None
        lam = casadi.SX.sym("lam_g", self.n_g)
        if settings.hessian == "exact":
            hessian = casadi.hessian(f + casadi.dot(lam, g), x)[0]
        elif least_squares is not None:
            jr = casadi.jacobian(least_squares.residual, x)
            hessian = 2 * casadi.mtimes(jr.T, casadi.mtimes(casadi.diag(casadi.DM(least_squares.weights)), jr))
            hessian = hessian + casadi.hessian(least_squares.other, x)[0]
        else:
            hessian = casadi.hessian(f, x)[0]
        hessian = hessian + settings.regularization * casadi.SX.eye(self.n_x)
        gradient = casadi.gradient(f, x)
        jacobian = casadi.jacobian(g, x)

        stages: StageDims | None = None
        if backend.structured:
            if states is None:
                raise ConfigError(f"QP solver {settings.qp_solver!r} needs the problem's stages", path="mpc.sqp.qp_solver")
            structure = detect_structure(x, g, self.lbg, self.ubg, states)
            layout = _lift(structure, hessian.sparsity(), self.n_x)
            stages = StageDims(horizon=layout.horizon, nx=layout.nx, nu=layout.nu, ng=layout.ng)
        else:
            layout = _identity_layout(self.n_x, self.n_g)
        self.layout = layout
        h_q, grad_q, g_q, a_q = layout.transform(hessian, gradient, g, jacobian)
        try:
            self._qp_data = casadi.Function(f"{name}_qp_data", [x, p, lam], [h_q, grad_q, g_q, a_q, f, g], options)
        except RuntimeError as error:
            raise ConfigError(f"cannot compile the SQP functions: {error}", path="mpc.sqp.jit") from None
        self._qp_lower, self._qp_upper = layout.bounds(self.lbg, self.ubg)
        shape = QpShape(
            n=layout.n_z, m=layout.n_rows, equality=self._qp_lower == self._qp_upper,
            hessian=h_q.sparsity(), constraints=a_q.sparsity(), stages=stages,
        )
        self._qp = backend.create(shape, name=name, options=settings.qp_options)
        self._lam_qp = np.zeros(layout.n_rows)

    def reset(self) -> None:
        """Forget the multipliers, factorisation and active sets of earlier
        calls: the next call behaves as the first one after construction."""
        self._lam_qp = np.zeros(self.layout.n_rows)
        self._factor = None
        self._qp.reset()
        self._convexify.reset()

    # ------------------------------------------------------------------ solve

    def solve(
        self, p: np.ndarray, *, x0: np.ndarray, lam_g0: np.ndarray | None = None
    ) -> SqpOutput:
        """Iterate from ``x0`` (and ``lam_g0``, else the last call's QP multipliers)."""
        settings = self.settings
        x = np.array(x0, dtype=float, copy=True)
        if x.shape != (self.n_x,):
            raise ValueError(f"initial guess: expected {self.n_x} values, got {x.shape}")
        if lam_g0 is not None:
            self._lam_qp = self.layout.duals_to_qp(np.asarray(lam_g0, float), self._lam_qp)
        lam = self.layout.duals_from_qp(self._lam_qp)
        if self._dense is not None:
            self._dense.begin(x, p)
        status = "iteration_budget"
        iterations = 0
        violation = np.inf
        smallest_step = 1.0
        accepted: tuple[float, float] | None = None  # (cost, violation) at x, when known
        for iterations in range(1, settings.max_iterations + 1):
            h, grad_value, g_value, a, cost_value, g_nlp = self._linearize(x, p, lam)
            if not (np.all(np.isfinite(g_value)) and np.all(np.isfinite(grad_value))):
                raise SolverError("non-finite constraint or gradient values", problem=self.name, status="non_finite_evaluation")
            if self._dense is not None:
                kkt_violation = self._kkt_point(lam)
                if kkt_violation is not None:
                    status, accepted = "converged", (cost_value, kkt_violation)
                    break
            solution = self._qp.solve(
                h=h, g=grad_value, a=a, lba=self._qp_lower - g_value, uba=self._qp_upper - g_value,
                lam_a0=self._lam_qp, factor=self._factor,
            )
            if not solution.success:
                raise SolverError(
                    f"QP of iteration {iterations} failed", problem=self.name, status=f"qp_failed: {solution.status}"
                )
            step_qp, lam_qp = solution.x, solution.lam_a
            if not (np.all(np.isfinite(step_qp)) and np.all(np.isfinite(lam_qp))):
                raise SolverError("QP returned non-finite values", problem=self.name, status="qp_non_finite")
            step = step_qp[self.layout.x_position]
            alpha = 1.0
            if settings.line_search:
                correction = functools.partial(
                    self._second_order_correction, h=h, gradient=grad_value, a=a, g_value=g_value
                )
                alpha, accepted, corrected = self._line_search(
                    x, p, step, cost=cost_value, constraints=g_nlp,
                    slope=float(grad_value @ step_qp), multipliers=lam_qp, correction=correction,
                )
                if corrected is not None:
                    step, lam_qp = corrected
                else:
                    step = alpha * step
                    lam_qp = self._lam_qp + alpha * (lam_qp - self._lam_qp)
            smallest_step = min(smallest_step, alpha)
            x += step
            self._lam_qp = lam_qp
            lam = self.layout.duals_from_qp(lam_qp)
            last_step = float(np.max(np.abs(step), initial=0.0))
            if last_step <= settings.tolerance:
                violation = accepted[1] if accepted is not None else self._violation(x, p)[1]
                if violation <= self.feasibility_tolerance:
                    status = "converged"
                    break
        cost, violation = accepted if accepted is not None else self._violation(x, p)
        if (status != "converged" and settings.restore_feasibility and self._dense is not None
                and violation > self.feasibility_tolerance):
            restored = self._restore(x, p, h=h, a=a)
            if restored is not None:
                correction = float(np.max(np.abs(restored[0] - x), initial=0.0))
                x, (cost, violation) = restored
                # The last step and the restoration were both within the step
                # tolerance and the point is feasible: the convergence test holds.
                if (violation <= self.feasibility_tolerance and last_step <= settings.tolerance
                        and correction <= settings.tolerance):
                    status = "converged"
        if status != "converged" and settings.max_iterations > 1 and settings.require_convergence:
            raise SolverError(
                f"not converged in {settings.max_iterations} iterations", problem=self.name, status="max_iterations"
            )
        if not np.isfinite(cost):
            raise SolverError("non-finite cost", problem=self.name, status="non_finite_evaluation")
        return SqpOutput(
            x=x, lam_g=lam, cost=cost, iterations=iterations, status=status, violation=violation,
            step_length=smallest_step,
        )

    def _linearize(self, x: np.ndarray, p: np.ndarray, lam: np.ndarray):
        """The QP's data at ``(x, λ)``: Hessian, gradient, constraint values
        and Jacobian (QP layout), the cost and the NLP's constraint values."""
        if self._dense is not None:
            data = self._dense.evaluate(x, p, lam)
            self._data = data
            h, gradient, self._factor = self._convexify(data, lam=lam, lower=self.lbg, upper=self.ubg)
            return h, gradient, data.g, data.a, data.cost, data.g
        h, grad, g_value, a, cost_value, g_nlp = self._qp_data(x, p, lam)
        return h, np.asarray(grad).ravel(), np.asarray(g_value).ravel(), a, float(cost_value), np.asarray(g_nlp).ravel()

    def _kkt_point(self, lam: np.ndarray) -> float | None:
        """The largest violation if the last dense linearisation is a KKT
        point with multipliers ``lam`` (to ``stationarity_tolerance``), else
        None."""
        data, tolerance = self._data, self.settings.stationarity_tolerance
        _, violation = self._excess(data.g)
        if violation > self.feasibility_tolerance:
            return None
        if float(np.max(np.abs(data.gradient + data.a.T @ lam), initial=0.0)) > tolerance:
            return None
        bound = np.where(lam > 0, self.ubg, self.lbg)
        active = lam != 0
        complementarity = float(np.max(np.abs(lam[active] * (data.g[active] - bound[active])), initial=0.0))
        return violation if complementarity <= tolerance else None

    def _restore(self, x: np.ndarray, p: np.ndarray, *, h, a):
        """``x + d`` with ``d`` the smallest step in the norm of ``h`` that
        satisfies the constraints linearised with the last Jacobian ``a``
        around their values at ``x``; ``None`` if the QP fails or the point
        is no less violated. Returns the point and its (cost, violation)."""
        _, g_value = self._fg(x, p)
        _, before = self._excess(g_value)
        values = self.layout.bounds_values(g_value)
        solution = self._qp.solve(
            h=h, g=np.zeros(h.shape[0]), a=a, lba=self._qp_lower - values, uba=self._qp_upper - values,
            lam_a0=self._lam_qp, factor=self._factor,
        )
        if not solution.success or not np.all(np.isfinite(solution.x)):
            return None
        trial = x + solution.x[self.layout.x_position]
        f, g = self._fg(trial, p)
        _, largest = self._excess(g)
        if not (np.isfinite(f) and largest < before):
            return None
        return trial, (f, largest)

    def _second_order_correction(
        self, x: np.ndarray, p: np.ndarray, step: np.ndarray, g_trial: np.ndarray, *, h, gradient, a, g_value
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The step recomputed with the constraints' values at ``x + step``
        (``g(x + d) − A d`` in place of ``g(x)``): the same QP matrices, so it
        corrects the second-order error of the nonlinear rows that makes the
        merit reject a good full step (the Maratos effect)."""
        shifted = self.layout.bounds_values(g_trial) - a @ step if self._dense is not None else None
        if shifted is None:
            return None
        solution = self._qp.solve(
            h=h, g=gradient, a=a, lba=self._qp_lower - shifted, uba=self._qp_upper - shifted,
            lam_a0=self._lam_qp, factor=self._factor,
        )
        if not solution.success or not np.all(np.isfinite(solution.x)):
            return None
        return solution.x[self.layout.x_position], solution.lam_a

    def _line_search(
        self, x: np.ndarray, p: np.ndarray, step: np.ndarray, *, cost: float, constraints: np.ndarray,
        slope: float, multipliers: np.ndarray, correction=None,
    ) -> tuple[float, tuple[float, float], tuple[np.ndarray, np.ndarray] | None]:
        """Backtracking on the ℓ1 merit ``φ = f + μ Σ violation`` (Armijo rule).

        ``μ`` exceeds the QP's largest multiplier, which makes the QP step a
        descent direction of ``φ``: ``Dφ = ∇fᵀd − μ‖violation‖₁`` (the step
        satisfies the linearised constraints). When the full step fails, a
        second-order correction is tried first (``correction``: returns the
        corrected step and its multipliers); then the step is halved up to
        ``line_search_backtracks`` times, the last trial taken if none
        passes. Returns the step fraction, ``(cost, largest violation)`` at
        the point taken and the corrected step if that was taken.
        """
        weight = 1.1 * float(np.max(np.abs(multipliers), initial=0.0)) + 1.0
        excess0, _ = self._excess(constraints)
        merit0 = cost + weight * excess0
        derivative = min(slope - weight * excess0, 0.0)
        alpha = 1.0
        for attempt in range(self.settings.line_search_backtracks + 1):
            f, g = self._fg(x + alpha * step, p)
            excess, largest = self._excess(g)
            merit = f + weight * excess
            last = attempt == self.settings.line_search_backtracks
            if last or (np.isfinite(merit) and merit <= merit0 + ARMIJO * alpha * derivative):
                return alpha, (f, largest), None
            if attempt == 0 and correction is not None:
                corrected = correction(x, p, step, g)
                if corrected is not None:
                    f_c, g_c = self._fg(x + corrected[0], p)
                    excess_c, largest_c = self._excess(g_c)
                    if np.isfinite(f_c) and f_c + weight * excess_c <= merit0 + ARMIJO * derivative:
                        return 1.0, (f_c, largest_c), corrected
            alpha *= 0.5
        raise AssertionError("unreachable")

    def _excess(self, g: np.ndarray) -> tuple[float, float]:
        """Sum and largest of the bound violations of ``g``."""
        below = np.maximum(self.lbg - g, 0.0)
        above = np.maximum(g - self.ubg, 0.0)
        return float(np.sum(below) + np.sum(above)), float(max(np.max(below, initial=0.0), np.max(above, initial=0.0)))

    def _violation(self, x: np.ndarray, p: np.ndarray) -> tuple[float, float]:
        """Cost and largest constraint violation at ``x``."""
        f, g = self._fg(x, p)
        return f, self._excess(g)[1]

    def _fg(self, x: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
        """Cost and constraint values at ``x``."""
        if self._dense is not None:
            return self._dense.cost_constraints(x, p)
        f, g = self._cost_constraints(x, p)
        return float(f), np.asarray(g).ravel()


# ---------------------------------------------------------------------- layouts


@dataclass
class _QpLayout:
    """How the QP's variables and rows relate to the NLP's.

    ``x_position[i]``: QP index of NLP variable ``i``. ``row_source[r]``: NLP
    row of QP row ``r`` (−1 for a copy row), ``row_scale[r]`` its factor.
    ``copies``: (QP index of the copy, NLP variable it copies).
    """

    n_z: int
    x_position: np.ndarray
    row_source: np.ndarray
    row_scale: np.ndarray
    copies: list[tuple[int, int]]
    hessian_map: np.ndarray | None  # (n, 2) QP (row, col) of each Hessian entry, in NLP triplet order
    horizon: int = 0
    nx: list[int] = field(default_factory=list)
    nu: list[int] = field(default_factory=list)
    ng: list[int] = field(default_factory=list)

    @property
    def n_rows(self) -> int:
        return len(self.row_source)

    def transform(self, hessian, gradient, g, jacobian):
        n_z, pos = self.n_z, self.x_position
        # Hessian.
        rows, cols = hessian.sparsity().get_triplet()
        values = hessian.nonzeros()
        if self.hessian_map is not None:
            h_rows, h_cols = self.hessian_map[:, 0], self.hessian_map[:, 1]
        else:
            h_rows, h_cols = pos[np.asarray(rows)], pos[np.asarray(cols)]
        h_q = _triplet(h_rows, h_cols, values, n_z, n_z)
        grad_q = _triplet(pos, np.zeros(len(pos), int), [gradient[i] for i in range(gradient.shape[0])], n_z, 1)
        # Rows.
        j_rows, j_cols = jacobian.sparsity().get_triplet()
        j_values = jacobian.nonzeros()
        new_row_of = np.full(g.shape[0], -1)
        source = self.row_source
        new_row_of[source[source >= 0]] = np.flatnonzero(source >= 0)
        scale_of = np.zeros(g.shape[0])
        scale_of[source[source >= 0]] = self.row_scale[source >= 0]
        a_rows = [int(new_row_of[r]) for r in j_rows]
        a_cols = [int(pos[c]) for c in j_cols]
        a_values = [v * scale_of[r] if scale_of[r] != 1.0 else v for v, r in zip(j_values, j_rows)]
        g_entries = []
        for new_row, old_row in enumerate(source):
            if old_row >= 0:
                g_entries.append(g[int(old_row)] * float(self.row_scale[new_row]))
            else:
                g_entries.append(casadi.SX(0))
        copy_rows = np.flatnonzero(source < 0)
        for row, (copy_index, original) in zip(copy_rows, self.copies):
            a_rows += [int(row), int(row)]
            a_cols += [int(pos[original]), int(copy_index)]
            a_values += [casadi.SX(1.0), casadi.SX(-1.0)]
        a_q = _triplet(np.array(a_rows), np.array(a_cols), a_values, self.n_rows, n_z)
        g_q = casadi.vertcat(*g_entries)
        return h_q, grad_q, g_q, a_q

    def bounds_values(self, g: np.ndarray) -> np.ndarray:
        """Constraint values ``g`` (NLP rows) in the QP's row order and scale
        (identity layouts only)."""
        if self.copies or not np.array_equal(self.row_source, np.arange(len(g))):
            raise ConfigError("internal error: bounds_values needs an identity layout")
        return g * self.row_scale

    def bounds(self, lbg: np.ndarray, ubg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lower = np.zeros(self.n_rows)
        upper = np.zeros(self.n_rows)
        real = self.row_source >= 0
        scale = self.row_scale[real]
        lo, up = lbg[self.row_source[real]] * scale, ubg[self.row_source[real]] * scale
        lower[real] = np.where(scale < 0, up, lo)
        upper[real] = np.where(scale < 0, lo, up)
        return lower, upper

    def duals_from_qp(self, lam_qp: np.ndarray) -> np.ndarray:
        lam = np.zeros(int(self.row_source.max()) + 1)
        real = self.row_source >= 0
        lam[self.row_source[real]] = lam_qp[real] * self.row_scale[real]
        return lam

    def duals_to_qp(self, lam_g: np.ndarray, previous: np.ndarray) -> np.ndarray:
        lam_qp = np.array(previous, copy=True)
        real = self.row_source >= 0
        lam_qp[real] = lam_g[self.row_source[real]] / self.row_scale[real]
        return lam_qp


def _triplet(rows, cols, values, n_rows: int, n_cols: int) -> casadi.SX:
    sparsity = casadi.Sparsity.triplet(n_rows, n_cols, [int(r) for r in rows], [int(c) for c in cols])
    # Sparsity.triplet sorts the entries (column-major); order the values the same way.
    order = np.lexsort((np.asarray(rows), np.asarray(cols)))
    if len(set(zip(map(int, rows), map(int, cols)))) != len(order):
        raise ConfigError("internal error: duplicate QP matrix entries")
    return casadi.SX(sparsity, casadi.vertcat(*[values[i] for i in order]) if len(order) else casadi.SX(0, 1))


def _identity_layout(n_x: int, n_g: int) -> _QpLayout:
    return _QpLayout(
        n_z=n_x, x_position=np.arange(n_x), row_source=np.arange(n_g), row_scale=np.ones(n_g),
        copies=[], hessian_map=None,
    )


def _lift(structure: OcpStructure, hessian: casadi.Sparsity, n_x: int) -> _QpLayout:
    """Stage-wise QP layout with copies of the variables that the Hessian couples
    to the next stage."""
    n_stages = len(structure.nx)
    stage = np.empty(n_x, dtype=int)
    offset = 0
    is_state = np.zeros(n_x, dtype=bool)
    for k in range(n_stages):
        block = structure.x_order[offset : offset + structure.nx[k] + structure.nu[k]]
        stage[block] = k
        is_state[block[: structure.nx[k]]] = True
        offset += structure.nx[k] + structure.nu[k]
    rows, cols = (np.asarray(v) for v in hessian.get_triplet())
    lifted: list[list[int]] = [[] for _ in range(n_stages)]  # per stage k >= 1: NLP variables of k-1 copied
    for r, c in zip(rows, cols):
        a, b = (r, c) if stage[r] <= stage[c] else (c, r)
        gap = stage[b] - stage[a]
        if gap > 1:
            raise ConfigError(f"the cost couples variables {a} and {b} of stages {stage[a]} and {stage[b]}")
        if gap == 1 and a not in lifted[stage[b]]:
            lifted[stage[b]].append(int(a))
    # QP order per stage: states, copies, controls.
    x_position = np.empty(n_x, dtype=int)
    copy_index: dict[int, int] = {}  # NLP variable -> QP index of its copy
    nx, nu = [], []
    index = 0
    offset = 0
    for k in range(n_stages):
        states = structure.x_order[offset : offset + structure.nx[k]]
        controls = structure.x_order[offset + structure.nx[k] : offset + structure.nx[k] + structure.nu[k]]
        offset += structure.nx[k] + structure.nu[k]
        x_position[states] = index + np.arange(len(states))
        index += len(states)
        for original in lifted[k]:
            copy_index[original] = index
            index += 1
        x_position[controls] = index + np.arange(len(controls))
        index += len(controls)
        nx.append(len(states) + len(lifted[k]))
        nu.append(len(controls))
    # Rows: per stage, the gap rows (states of k+1, then the copy rows), then path rows.
    row_source, row_scale, copies = [], [], []
    offset = 0
    for k in range(n_stages):
        if k + 1 < n_stages:
            n_gap = structure.nx[k + 1]
            row_source += list(structure.g_order[offset : offset + n_gap])
            row_scale += list(structure.g_scale[offset : offset + n_gap])
            offset += n_gap
            for original in lifted[k + 1]:
                row_source.append(-1)
                row_scale.append(1.0)
                copies.append((copy_index[original], original))
        n_path = structure.ng[k]
        row_source += list(structure.g_order[offset : offset + n_path])
        row_scale += list(structure.g_scale[offset : offset + n_path])
        offset += n_path
    hessian_map = np.empty((len(rows), 2), dtype=int)
    for i, (r, c) in enumerate(zip(rows, cols)):
        qr, qc = x_position[r], x_position[c]
        if stage[r] == stage[c] - 1:
            qr = copy_index[int(r)]
        elif stage[c] == stage[r] - 1:
            qc = copy_index[int(c)]
        hessian_map[i] = (qr, qc)
    return _QpLayout(
        n_z=index, x_position=x_position, row_source=np.asarray(row_source, dtype=int),
        row_scale=np.asarray(row_scale, dtype=float), copies=copies, hessian_map=hessian_map,
        horizon=n_stages - 1, nx=nx, nu=nu, ng=list(structure.ng),
    )
