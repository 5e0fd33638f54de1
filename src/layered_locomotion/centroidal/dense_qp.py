"""Dense QP data for the SQP on condensed problems.

A condensed problem (``formulation: condensed``) has a few hundred variables
and no equality rows; its QP is small and dense, and the dense active-set
solver (:mod:`~layered_locomotion.centroidal.active_set_qp`), warm-started
with the previous active set, solves it in a handful of steps where an
interior point needs fifteen or more.

:class:`DenseLinearization` builds each iteration's QP from CasADi Functions
evaluated into preallocated NumPy buffers (:class:`Buffered`): the
Gauss-Newton Hessian ``2 Jᵀ W J`` of the least-squares cost (its part from
the residuals that are linear in ``x`` once per solve), the cost gradient,
the constraints and their Jacobian, and, with ``constraint_curvature``, the
constraints' curvature weighted by the multipliers. :class:`Convexifier`
turns that into a positive definite Hessian keeping as much curvature as it
can.
"""

from __future__ import annotations

from typing import Any, Mapping, NamedTuple

import casadi
import numpy as np
from scipy.linalg.lapack import dpotrf



LINEAR_VARIABLE_PROXIMAL = 1.0
"""Proximal weight on variables that no cost term curves (slacks)."""


class DenseQpData(NamedTuple):
    """One SQP iteration's QP ``min ½ dᵀHd + gradᵀd s.t. lba <= A d <= uba``
    (bounds relative to the constraint values ``g``) and the cost at the point."""

    h: np.ndarray
    gradient: np.ndarray
    g: np.ndarray
    a: np.ndarray
    cost: float
    curvature: np.ndarray | None = None  # constraints' curvature, to add where it keeps h positive definite


def sx_function(name: str, inputs: list, outputs: list, options: Mapping[str, Any] | None = None) -> casadi.Function:
    """A CasADi SX Function with common subexpressions merged (``cse``).

    Merging only shares identical operations on identical operands, so the
    values are the same bits as without it; the instruction count of the
    problem's Functions drops by 10-45 % (the forms' Jacobian the most)."""
    return casadi.Function(name, inputs, outputs, {"cse": True, **(options or {})})


class Buffered:
    """A CasADi Function evaluated into preallocated dense NumPy arrays
    (``Function.buffer``: no DM conversion per call)."""

    def __init__(self, function: casadi.Function) -> None:
        self.function = function
        self._buffer, self._trigger = function.buffer()
        self.inputs = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        # Dense outputs as matrices; sparse ones as their nonzeros.
        self.outputs = [
            np.zeros(function.sparsity_out(i).shape, order="F") if function.sparsity_out(i).is_dense()
            else np.zeros(function.nnz_out(i))
            for i in range(function.n_out())
        ]
        for i, array in enumerate(self.inputs):
            self._buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(self.outputs):
            self._buffer.set_res(i, memoryview(array.reshape(-1, order="F")))

    def __call__(self, *arguments: np.ndarray) -> list[np.ndarray]:
        for target, value in zip(self.inputs, arguments):
            target[:] = value
        self._trigger()
        return self.outputs


class DenseLinearization:
    """Gauss-Newton linearisation of ``min Σ w r² + other s.t. lbg <= g <= ubg``.

    Rows that are linear in ``x`` (most residuals; friction cones and contact
    boxes) have a Jacobian that changes only with the parameters: it is
    evaluated once per solve (:meth:`begin`), with the part ``2 J_linᵀ W
    J_lin`` of the Hessian, and each iteration evaluates only the nonlinear
    rows (angular momentum residuals; the V̇ and angular-momentum constraint
    rows).

    Args:
        x, p: decision variables and parameters (SX).
        residual, weights, other: the cost (see :class:`~layered_locomotion.centroidal.nlp.LeastSquares`).
        g: constraints.
        regularization: ρ added to the Hessian's diagonal.
        constraint_curvature: report the constraints' curvature ``Σ λ_i ∇²g_i``
            (from the previous iteration's multipliers) next to the
            Gauss-Newton Hessian (:class:`Convexifier` combines them). Without
            it the bilinear V̇ rows make the SQP converge only linearly.
        quadratic_forms: row -> ``(y, Q)`` for rows ``½ yᵀQy + (affine)``:
            their curvature comes from ``y``'s Jacobian alone.
    """

    def __init__(self, *, name: str, x, p, residual, weights: np.ndarray, other, g, regularization: float,
                 constraint_curvature: bool = False,
                 quadratic_forms: Mapping[int, tuple[Any, np.ndarray]] | None = None) -> None:
        self.n_x, self.n_g = x.shape[0], g.shape[0]
        self.constraint_curvature = constraint_curvature
        weights = np.asarray(weights, float)
        nonlinear_residual = (
            np.array(casadi.which_depends(residual, x, 2, True), bool) if residual.shape[0] else np.zeros(0, bool)
        )
        nonlinear_row = np.array(casadi.which_depends(g, x, 2, True), bool)
        r_lin, r_nl = np.flatnonzero(~nonlinear_residual).tolist(), np.flatnonzero(nonlinear_residual).tolist()
        self._g_lin, self._g_nl = np.flatnonzero(~nonlinear_row), np.flatnonzero(nonlinear_row)
        jr_lin = casadi.jacobian(residual[r_lin], x)
        jr_nl = casadi.jacobian(residual[r_nl], x)
        self._w_nl = weights[r_nl][:, None]
        jg = casadi.jacobian(g, x)
        hessian_lin = 2 * casadi.mtimes(jr_lin.T, casadi.mtimes(casadi.diag(casadi.DM(weights[r_lin])), jr_lin))
        dense = casadi.densify
        self._per_solve = Buffered(sx_function(
            f"{name}_linear_rows", [x, p], [dense(hessian_lin), dense(jg[self._g_lin.tolist(), :])]))
        cost = casadi.sum1(casadi.DM(weights) * residual**2) + other if residual.shape[0] else other
        outputs = [cost, casadi.gradient(cost, x), g, dense(jr_nl), dense(jg[self._g_nl.tolist(), :])]
        other_hessian = casadi.hessian(other, x)[0]
        self._other_curved = other_hessian.nnz() > 0
        if self._other_curved:
            outputs.append(dense(other_hessian))
        self._per_iteration = Buffered(sx_function(f"{name}_nonlinear_rows", [x, p], outputs))
        self._cost_constraints = Buffered(sx_function(f"{name}_cost_constraints", [x, p], [cost, g]))
        # The constraints' curvature, evaluated only for the rows whose
        # multiplier is nonzero (the active ones). A row with a declared
        # quadratic form ½ yᵀQy has curvature J_yᵀ Q J_y (exact for an affine
        # y), from y's Jacobian; any other row its CasADi Hessian, evaluated
        # once per solve when the row is quadratic (its Hessian is constant).
        # index in g_nl -> (group, offset in the group's stacked y, Q); group 0
        # holds the forms whose y is affine in x (the V̇ rows): their Jacobian
        # depends on the parameters alone and is evaluated once per solve.
        self._forms: dict[int, tuple[int, int, np.ndarray]] = {}
        self._row_curvature: list[tuple[Buffered, np.ndarray, np.ndarray, bool] | None] = []
        self._curvature_cache: dict[int, np.ndarray] = {}
        self._form_jacobians: list[Buffered | None] = [None, None]
        self._constant_form_jacobian: np.ndarray | None = None
        if constraint_curvature:
            forms = quadratic_forms or {}
            inners: tuple[list, list] = ([], [])
            offsets = [0, 0]
            for index, row in enumerate(self._g_nl.tolist()):
                if row in forms:
                    inner, form = forms[row]
                    inner = casadi.vec(inner)
                    group = 1 if any(casadi.which_depends(inner, x, 2, True)) else 0
                    symmetric = 0.5 * (np.asarray(form, float) + np.asarray(form, float).T)
                    self._forms[index] = (group, offsets[group], symmetric)
                    inners[group].append(inner)
                    offsets[group] += inner.numel()
                    self._row_curvature.append(None)
                    continue
                row_hessian = casadi.hessian(g[row], x)[0]
                quadratic = not any(casadi.which_depends(casadi.gradient(g[row], x), x, 2, True))
                rows, cols = (np.asarray(v, int) for v in row_hessian.sparsity().get_triplet())
                function = sx_function(f"{name}_curvature_{row}", [x, p], [row_hessian])
                self._row_curvature.append((Buffered(function), rows, cols, quadratic))
            if inners[0] or inners[1]:
                # One Jacobian of every form's y, split by rows: the same
                # expressions (and bits) as a single Function of all of them.
                jacobian = casadi.densify(casadi.jacobian(casadi.vertcat(*inners[0], *inners[1]), x))
                for group, rows in enumerate((range(offsets[0]), range(offsets[0], offsets[0] + offsets[1]))):
                    if len(rows):
                        self._form_jacobians[group] = Buffered(
                            sx_function(f"{name}_forms_{group}", [x, p], [jacobian[list(rows), :]]))
        # Variables with no curvature at all (the slacks, whose cost is
        # linear) get a unit proximal term: an active-set QP needs a well
        # conditioned Hessian, and a slack's step is set by its bound anyway
        # (its cost pushes it onto it), so the term changes no step that matters.
        curved = np.zeros(self.n_x, bool)
        for matrix in (jr_lin, jr_nl, other_hessian):
            curved[np.unique(np.asarray(matrix.sparsity().get_triplet()[1], int))] = True
        self._diagonal = np.where(curved, regularization, max(regularization, LINEAR_VARIABLE_PROXIMAL))
        self._hessian_lin = np.zeros((self.n_x, self.n_x))
        self._a = np.zeros((self.n_g, self.n_x))

    def begin(self, x: np.ndarray, p: np.ndarray) -> None:
        """Evaluate the rows that are linear in ``x`` for this solve's parameters."""
        self._curvature_cache.clear()
        if self._form_jacobians[0] is not None:
            self._constant_form_jacobian = self._form_jacobians[0](x, p)[0]
        hessian_lin, jg_lin = self._per_solve(x, p)
        self._hessian_lin[:] = hessian_lin
        self._hessian_lin[np.diag_indices(self.n_x)] += self._diagonal
        self._a[self._g_lin] = jg_lin

    def cost_constraints(self, x: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
        """Cost and constraint values at ``x``."""
        cost, g = self._cost_constraints(x, p)
        return float(cost[0, 0]), g.ravel(order="F").copy()

    def evaluate(self, x: np.ndarray, p: np.ndarray, lam: np.ndarray | None = None) -> DenseQpData:
        """The QP at ``x`` (``lam``: the constraints' multipliers, for the curvature)."""
        evaluated = self._per_iteration(x, p)
        cost, gradient, g, jr_nl, jg_nl = evaluated[:5]
        h = jr_nl.T @ (self._w_nl * jr_nl)
        h *= 2.0
        h += self._hessian_lin
        if self._other_curved:
            h += evaluated[5]
        self._a[self._g_nl] = jg_nl
        curvature = None
        if self.constraint_curvature and lam is not None:
            multipliers = lam[self._g_nl]
            active = np.flatnonzero(multipliers)
            with_form = [index for index in active if index in self._forms]
            if with_form:
                # Σ λ_i J_iᵀ Q_i J_i as one product: J_activeᵀ (blockdiag(λ_i Q_i) J_active).
                jacobians = [self._constant_form_jacobian, None]
                if any(self._forms[index][0] == 1 for index in with_form):
                    jacobians[1] = self._form_jacobians[1](x, p)[0]
                blocks = [self._forms[index] for index in with_form]
                parts = [jacobians[group][offset: offset + form.shape[0]] for group, offset, form in blocks]
                stacked = np.vstack(parts)
                weighted = np.vstack([
                    multipliers[index] * (form @ part)
                    for index, (_, _, form), part in zip(with_form, blocks, parts)
                ])
                curvature = stacked.T @ weighted
            for index in active:
                if index in self._forms:
                    continue
                function, rows, cols, quadratic = self._row_curvature[index]
                values = self._curvature_cache.get(index) if quadratic else None
                if values is None:
                    values = function(x, p)[0].ravel().copy()
                    if quadratic:
                        self._curvature_cache[index] = values
                if curvature is None:
                    curvature = np.zeros((self.n_x, self.n_x))
                curvature[rows, cols] += multipliers[index] * values
        return DenseQpData(h=h, gradient=gradient.ravel(order="F").copy(), g=g.ravel(order="F").copy(),
                           a=self._a, cost=float(cost[0, 0]), curvature=curvature)


class Convexifier:
    """A positive definite QP Hessian with as much of the constraints'
    curvature as can be kept.

    In order, the first that is positive definite:

    1. the exact model ``h + curvature``;
    2. the exact model plus an augmented-Lagrangian term ``ρ/2 ‖A_W d − t_W‖²``
       on the rows active at the previous iteration (``lam ≠ 0``, set ``W``;
       ``t_W`` the step to the active bound), ``ρ`` raised until it is
       positive definite: while ``W`` stays active the term vanishes with its
       gradient, so the QP's solution is the exact model's;
    3. ``h + c·curvature`` for ``c`` = ½, ¼;
    4. ``h`` (Gauss-Newton).

    The last ``ρ`` that worked is tried first next time.
    """

    RHO_STEPS = (1e-2, 1e-1, 1.0, 1e1, 1e2)

    def __init__(self) -> None:
        self._first_rho = 0
        self.last_mode = ""

    def reset(self) -> None:
        """Start the ρ search from its smallest value again."""
        self._first_rho = 0

    def __call__(
        self, data: DenseQpData, *, lam: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Returns the Hessian, the gradient and the Hessian's lower Cholesky
        factor (None if not even ``h`` is positive definite)."""
        h, gradient, curvature = data.h, data.gradient, data.curvature
        if curvature is not None:
            exact = h + curvature
            factor, info = dpotrf(exact, lower=1, clean=1)
            if info == 0:
                self.last_mode = "exact"
                return exact, gradient, factor
            active = np.flatnonzero(lam)
            if active.size:
                rows = data.a[active]
                target = np.where(lam[active] > 0, upper[active], lower[active]) - data.g[active]
                gram = rows.T @ rows
                scale = max(float(np.max(np.abs(np.diag(exact)))), 1.0) / max(float(np.max(np.diag(gram))), 1e-12)
                for index in range(self._first_rho, len(self.RHO_STEPS)):
                    rho = scale * self.RHO_STEPS[index]
                    factor, info = dpotrf(exact + rho * gram, lower=1, clean=1)
                    if info == 0:
                        self._first_rho = max(index - 1, 0)
                        self.last_mode = "augmented"
                        return exact + rho * gram, gradient - rho * (rows.T @ target), factor
                self._first_rho = 0
            for fraction in (0.5, 0.25):
                trial = h + fraction * curvature
                factor, info = dpotrf(trial, lower=1, clean=1)
                if info == 0:
                    self.last_mode = f"scaled_{fraction}"
                    return trial, gradient, factor
        factor, info = dpotrf(h, lower=1, clean=1)
        self.last_mode = "gauss_newton"
        return h, gradient, (factor if info == 0 else None)
