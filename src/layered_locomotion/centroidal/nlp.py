"""A small builder of parametric NLPs on CasADi, compiled once into a solver
(an ``nlpsol`` or the package's SQP) and solved many times with new
parameters and warm starts.

Every solve is checked the same way whatever the solver: the constraint
residuals are evaluated at the returned point and reported per constraint
family, and ``success`` means the solver converged *and* every row holds to
the stated feasibility tolerance.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Mapping, NamedTuple, Sequence

import casadi
import numpy as np

from layered_locomotion.exceptions import ConfigError, PluginError, SolverError
from layered_locomotion.messages import SolverStats

if TYPE_CHECKING:
    from layered_locomotion.centroidal.sqp import SqpSettings, SqpSolver


@dataclass
class _Block:
    name: str
    symbol: casadi.SX
    offset: int
    shape: tuple[int, int]


class LeastSquares(NamedTuple):
    """The cost as ``Σ w r(x, p)² + other(x, p)``.

    Attributes:
        residual: (n_r,) residual expressions.
        weights: (n_r,) non-negative weights.
        other: the rest of the cost (general terms).
    """

    residual: casadi.SX
    weights: np.ndarray
    other: casadi.SX


class QuadraticForm(NamedTuple):
    """A constraint row's structure ``½ yᵀQy + (affine in x)``.

    Attributes:
        inner: ``y`` (SX column), best affine in the variables.
        form: ``Q`` (symmetric, may be indefinite).
    """

    inner: casadi.SX
    form: np.ndarray


class NlpBuilder:
    """Collects named decision variables, parameters, constraints and a cost.

    Variables and parameters are CasADi ``SX`` matrices; constraints are
    ``lower <= expression <= upper`` with NumPy bounds.
    """

    def __init__(self) -> None:
        self._variables: list[_Block] = []
        self._parameters: list[_Block] = []
        self._constraints: list[tuple[casadi.SX, np.ndarray, np.ndarray, str, float]] = []
        self._cost: casadi.SX = casadi.SX(0)
        self._residuals: list[tuple[casadi.SX, np.ndarray]] = []
        self._outputs: dict[str, casadi.SX] = {}
        self._forms: dict[int, QuadraticForm] = {}  # row -> its quadratic form
        self._n_x = 0
        self._n_p = 0

    def variable(self, name: str, rows: int, cols: int = 1) -> casadi.SX:
        symbol = casadi.SX.sym(name, rows, cols)
        self._variables.append(_Block(name, symbol, self._n_x, (rows, cols)))
        self._n_x += rows * cols
        return symbol

    def parameter(self, name: str, rows: int, cols: int = 1) -> casadi.SX:
        symbol = casadi.SX.sym(name, rows, cols)
        self._parameters.append(_Block(name, symbol, self._n_p, (rows, cols)))
        self._n_p += rows * cols
        return symbol

    def constrain(
        self,
        expression: casadi.SX,
        lower: Any = -np.inf,
        upper: Any = np.inf,
        *,
        family: str = "other",
        scale: float = 1.0,
        quadratic_form: "QuadraticForm | None" = None,
    ) -> None:
        """Add ``lower <= expression <= upper`` (element-wise; bounds broadcast).

        Args:
            family: groups rows for the residuals reported per solve
                (``SolverStats.violations``): ``dynamics``, ``friction_cone``,
                ``contact_box``, ``lyapunov_decrease``, ``angular_momentum``,
                ``slack_bounds``, or an extension's own name.
            scale: the solver sees ``scale · expression`` (rows of order one
                condition the QPs better); violations are reported unscaled.
            quadratic_form: for a one-row constraint ``½ yᵀQy + a(x)`` with
                ``a`` affine in ``x``: its structure, from which the SQP takes
                the convex part of the row's curvature (``J_yᵀ Q₊ J_y``,
                generalised Gauss-Newton) instead of the exact, indefinite one.
        """
        if not scale > 0:
            raise ValueError("constraint scale must be positive")
        if quadratic_form is not None:
            if expression.numel() != 1:
                raise ValueError("a quadratic form describes a one-row constraint")
            self._forms[sum(c[0].shape[0] for c in self._constraints)] = quadratic_form
        expression = casadi.vec(expression)
        size = expression.shape[0]
        lower = np.broadcast_to(np.asarray(lower, dtype=float).ravel(order="F"), (size,))
        upper = np.broadcast_to(np.asarray(upper, dtype=float).ravel(order="F"), (size,))
        self._constraints.append((scale * expression, scale * lower, scale * upper, family, scale))

    def equal(self, left: casadi.SX, right: Any, *, family: str = "other") -> None:
        """Add ``left == right``."""
        self.constrain(left - right, 0.0, 0.0, family=family)

    def add_cost(self, term: casadi.SX) -> None:
        """Add a general cost term (the SQP uses its exact Hessian)."""
        self._cost = self._cost + term

    def add_least_squares(self, residual: casadi.SX, weight: Any) -> None:
        """Add ``Σ weight r²`` over the entries of ``residual`` (``weight``
        broadcasts). Least-squares terms give the SQP its Gauss-Newton Hessian
        ``2 Jᵀ W J``."""
        residual = casadi.vec(residual)
        weights = np.broadcast_to(np.asarray(weight, dtype=float).ravel(order="F"), (residual.shape[0],)).copy()
        if np.any(weights < 0):
            raise ValueError("least-squares weights must be non-negative")
        self._residuals.append((residual, weights))

    def output(self, name: str, expression: casadi.SX) -> None:
        """Report ``expression`` (of the variables and parameters) in the
        solution's values under ``name``; a variable of that name wins."""
        self._outputs[name] = expression

    def build(
        self,
        *,
        solver: str,
        options: Mapping[str, Any],
        name: str,
        sqp: "SqpSettings | None" = None,
        state_blocks: Sequence[str] = (),
        feasibility_tolerance: float = 1e-6,
    ) -> "CompiledNlp":
        """Compile the problem.

        Args:
            solver: an ``nlpsol`` plugin (``ipopt``, ``sqpmethod``, ``fatrop``...),
                or ``sqp`` / ``sqp_rti`` for :class:`~layered_locomotion.centroidal.sqp.SqpSolver`.
            options: ``nlpsol`` options (unused by ``sqp``/``sqp_rti``).
            name: problem name, reported in errors.
            sqp: settings of the SQP solver (``sqp``/``sqp_rti`` only).
            state_blocks: names (or name prefixes before ``/``) of the variable
                blocks that are states: column ``k`` of each is stage ``k``'s
                state (used by the structured QP solvers).
            feasibility_tolerance: largest constraint violation (unscaled
                problem units) of a successful solve.
        """
        x = casadi.vertcat(*[casadi.vec(b.symbol) for b in self._variables])
        p = casadi.vertcat(*[casadi.vec(b.symbol) for b in self._parameters])
        rows = self._constraints
        g = casadi.vertcat(*[c[0] for c in rows]) if rows else casadi.SX(0, 1)
        lbg = np.concatenate([c[1] for c in rows]) if rows else np.zeros(0)
        ubg = np.concatenate([c[2] for c in rows]) if rows else np.zeros(0)
        families = np.concatenate([[c[3]] * c[0].shape[0] for c in rows]) if rows else np.zeros(0, dtype=str)
        row_scale = np.concatenate([np.full(c[0].shape[0], c[4]) for c in rows]) if rows else np.zeros(0)
        if self._residuals:
            residual = casadi.vertcat(*[r for r, _ in self._residuals])
            weights = np.concatenate([w for _, w in self._residuals])
            least_squares = casadi.sum1(casadi.DM(weights) * residual**2)
        else:
            residual, weights, least_squares = casadi.SX(0, 1), np.zeros(0), casadi.SX(0)
        problem = {"x": x, "p": p, "f": self._cost + least_squares, "g": g}
        variable_names = {b.name for b in self._variables}
        common = dict(
            name=name,
            variables={b.name: b for b in self._variables},
            parameters={b.name: b for b in self._parameters},
            n_x=self._n_x,
            n_p=self._n_p,
            lbg=lbg,
            ubg=ubg,
            problem=problem,
            families=families,
            row_scale=row_scale,
            outputs={n: e for n, e in self._outputs.items() if n not in variable_names},
            feasibility_tolerance=feasibility_tolerance,
        )
        if solver in SQP_SOLVERS:
            from layered_locomotion.centroidal.sqp import SqpSettings, SqpSolver

            settings = sqp if sqp is not None else SqpSettings()
            if solver == "sqp_rti":
                settings = replace(settings, max_iterations=1)
            states = _stage_states(self._variables, state_blocks) if state_blocks else None
            backend = SqpSolver(
                name=name, problem=problem, lbg=lbg, ubg=ubg, settings=settings, states=states,
                least_squares=LeastSquares(residual, weights, self._cost),
                feasibility_tolerance=feasibility_tolerance,
                quadratic_forms={row: (form.inner, scale_of * form.form) for row, form in self._forms.items()
                                 for scale_of in [row_scale[row]]},
            )
            return CompiledNlp(function=None, sqp=backend, **common)
        try:
            function = casadi.nlpsol(name, solver, problem, dict(options))
        except RuntimeError as error:
            raise ConfigError(f"cannot create solver {solver!r} with options {dict(options)}: {error}") from None
        return CompiledNlp(function=function, **common)


SQP_SOLVERS = ("sqp", "sqp_rti")
"""Solver names served by :class:`~layered_locomotion.centroidal.sqp.SqpSolver`."""


def _stage_states(blocks: list[_Block], names: Sequence[str]) -> list[np.ndarray] | None:
    selected = [b for b in blocks if b.name in names or b.name.split("/")[0] in names]
    if not selected:
        return None
    columns = {b.shape[1] for b in selected}
    if len(columns) != 1:
        raise ConfigError(f"state blocks {[b.name for b in selected]} have different numbers of columns")
    stages = []
    for k in range(columns.pop()):
        stages.append(np.concatenate([b.offset + b.shape[0] * k + np.arange(b.shape[0]) for b in selected]))
    return stages


@dataclass
class NlpResult:
    """Solution of one solve: variable (and output) name -> value, the stats,
    and the raw primal/dual vectors for warm starting."""

    values: dict[str, np.ndarray]
    stats: SolverStats
    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray


class CompiledNlp:
    """A compiled parametric NLP: an ``nlpsol`` Function, or an :class:`SqpSolver`.

    ``uses_duals`` tells whether warm-starting the multipliers helps the solver
    (the MPC then passes the previous ``lam_g``)."""

    def __init__(
        self,
        *,
        name: str,
        function: casadi.Function | None,
        variables: dict[str, _Block],
        parameters: dict[str, _Block],
        n_x: int,
        n_p: int,
        lbg: np.ndarray,
        ubg: np.ndarray,
        problem: dict[str, Any],
        families: np.ndarray,
        row_scale: np.ndarray,
        outputs: Mapping[str, casadi.SX],
        feasibility_tolerance: float,
        sqp: "SqpSolver | None" = None,
    ) -> None:
        self.name = name
        self.problem = problem
        self.sqp = sqp
        self.uses_duals = sqp is not None
        self.function = function
        self.variables = variables
        self.parameters = parameters
        self.n_x = n_x
        self.n_p = n_p
        self.lbg = lbg
        self.ubg = ubg
        self.feasibility_tolerance = feasibility_tolerance
        self.row_scale = row_scale
        self.family_rows = {family: np.flatnonzero(families == family) for family in dict.fromkeys(families)}
        self.output_names = list(outputs)
        # One evaluation gives the cost, the constraints and the outputs at a point.
        from layered_locomotion.centroidal.dense_qp import Buffered, sx_function

        self._check = Buffered(sx_function(
            f"{name}_check", [problem["x"], problem["p"]],
            [problem["f"], casadi.densify(problem["g"]), *[casadi.densify(casadi.vec(e)) for e in outputs.values()]],
        ))
        self._output_shapes = [e.shape for e in outputs.values()]

    @property
    def n_g(self) -> int:
        return len(self.lbg)

    def pack_parameters(self, values: Mapping[str, Any]) -> np.ndarray:
        missing = set(self.parameters) - set(values)
        if missing:
            raise PluginError(
                f"{self.name}: parameters declared but given no value: {sorted(missing)} "
                "(an MPC's extra_parameters() must return every parameter its extend() declares)"
            )
        out = np.empty(self.n_p)
        for name, block in self.parameters.items():
            array = np.asarray(values[name], dtype=float)
            if array.size != block.shape[0] * block.shape[1]:
                raise PluginError(f"{self.name}: parameter {name!r}: expected shape {block.shape}, got {array.shape}")
            out[block.offset : block.offset + array.size] = np.reshape(array, block.shape).ravel(order="F")
        return out

    def pack_variables(self, values: Mapping[str, Any], *, default: float = 0.0) -> np.ndarray:
        """Primal vector from values by variable name (names that are not
        variables, e.g. outputs, are ignored)."""
        out = np.full(self.n_x, default)
        for name, value in values.items():
            block = self.variables.get(name)
            if block is None:
                continue
            size = block.shape[0] * block.shape[1]
            out[block.offset : block.offset + size] = np.reshape(
                np.asarray(value, dtype=float), block.shape
            ).ravel(order="F")
        return out

    def unpack_variables(self, x: np.ndarray) -> dict[str, np.ndarray]:
        out = {}
        for name, block in self.variables.items():
            size = block.shape[0] * block.shape[1]
            out[name] = np.reshape(x[block.offset : block.offset + size], block.shape, order="F")
        return out

    def evaluate(self, x: np.ndarray, p: np.ndarray) -> tuple[float, dict[str, float], dict[str, np.ndarray]]:
        """Cost, largest violation per family (unscaled) and outputs at ``x``."""
        raw = self._check(x, p)
        cost = float(raw[0][0, 0])
        g = raw[1].ravel(order="F")
        excess = np.maximum(np.maximum(self.lbg - g, g - self.ubg), 0.0) / self.row_scale
        excess[~np.isfinite(g)] = np.inf
        violations = {family: float(np.max(excess[rows], initial=0.0)) for family, rows in self.family_rows.items()}
        outputs = {
            name: np.reshape(value.ravel(order="F"), shape, order="F").copy()
            for name, value, shape in zip(self.output_names, raw[2:], self._output_shapes)
        }
        return cost, violations, outputs

    def reset(self) -> None:
        """Forget the solver's warm-start state (SQP multipliers, QP active
        sets); ``nlpsol`` solvers keep none between calls."""
        if self.sqp is not None:
            self.sqp.reset()

    def solve(
        self,
        parameters: Mapping[str, Any],
        *,
        initial_x: np.ndarray,
        lam_g: np.ndarray | None = None,
        lam_x: np.ndarray | None = None,
    ) -> NlpResult:
        """Solve and check the result. Raises :class:`SolverError` when the
        solver fails outright (no usable point); a point that is returned but
        not converged to tolerance comes back with ``stats.success`` False."""
        p = self.pack_parameters(parameters)
        if not np.all(np.isfinite(p)):
            raise SolverError("non-finite parameter values", problem=self.name, status="non_finite_parameters")
        began = time.perf_counter()
        if self.sqp is not None:
            try:
                output = self.sqp.solve(p, x0=initial_x, lam_g0=lam_g)
            except RuntimeError as error:
                if isinstance(error, SolverError):
                    raise
                raise SolverError(str(error).splitlines()[0], problem=self.name, status="exception") from None
            elapsed = time.perf_counter() - began
            x, lam, lam_bounds = output.x, output.lam_g, np.zeros(self.n_x)
            status, iterations, converged = output.status, output.iterations, output.status == "converged"
        else:
            arguments: dict[str, Any] = {"x0": initial_x, "p": p, "lbg": self.lbg, "ubg": self.ubg}
            if lam_g is not None:
                arguments["lam_g0"] = lam_g
            if lam_x is not None:
                arguments["lam_x0"] = lam_x
            try:
                raw = self.function(**arguments)
            except RuntimeError as error:  # CasADi raises on internal errors
                raise SolverError(str(error).splitlines()[0], problem=self.name, status="exception") from None
            elapsed = time.perf_counter() - began
            stats = self.function.stats()
            status = str(stats.get("return_status", stats.get("success", "unknown")))
            iterations = int(stats.get("iter_count", -1))
            x = np.asarray(raw["x"]).ravel()
            lam, lam_bounds = np.asarray(raw["lam_g"]).ravel(), np.asarray(raw["lam_x"]).ravel()
            converged = bool(stats.get("success", False))
            if not (converged and np.all(np.isfinite(x))):
                raise SolverError("solver did not converge", problem=self.name, status=status)
        cost, violations, outputs = self.evaluate(x, p)
        if not np.isfinite(cost):
            raise SolverError("non-finite cost", problem=self.name, status="non_finite_evaluation")
        feasible = max(violations.values(), default=0.0) <= self.feasibility_tolerance
        if converged and not feasible:
            status = f"{status}: infeasible_to_tolerance"
        solver_stats = SolverStats(
            success=converged and feasible,
            status=status,
            iterations=iterations,
            solve_time_s=elapsed,
            cost=cost,
            violations=violations,
            tolerance=self.feasibility_tolerance,
        )
        values = self.unpack_variables(x)
        values.update(outputs)
        return NlpResult(values=values, stats=solver_stats, x=x, lam_g=lam, lam_x=lam_bounds)
