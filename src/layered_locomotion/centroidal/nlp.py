"""A small builder of parametric NLPs on CasADi, compiled once into an
``nlpsol`` and solved many times with new parameters and warm starts."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import casadi
import numpy as np

from layered_locomotion.exceptions import ConfigError, SolverError
from layered_locomotion.messages import SolverStats

if TYPE_CHECKING:
    from layered_locomotion.centroidal.sqp import SqpSettings, SqpSolver


@dataclass
class _Block:
    name: str
    symbol: casadi.SX
    offset: int
    shape: tuple[int, int]


class NlpBuilder:
    """Collects named decision variables, parameters, constraints and a cost.

    Variables and parameters are CasADi ``SX`` matrices; constraints are
    ``lower <= expression <= upper`` with NumPy bounds.
    """

    def __init__(self) -> None:
        self._variables: list[_Block] = []
        self._parameters: list[_Block] = []
        self._constraints: list[tuple[casadi.SX, np.ndarray, np.ndarray]] = []
        self._cost: casadi.SX = casadi.SX(0)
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

    def constrain(self, expression: casadi.SX, lower: Any = -np.inf, upper: Any = np.inf) -> None:
        """Add ``lower <= expression <= upper`` (element-wise; bounds broadcast)."""
        expression = casadi.vec(expression)
        size = expression.shape[0]
        lower = np.broadcast_to(np.asarray(lower, dtype=float).ravel(order="F"), (size,))
        upper = np.broadcast_to(np.asarray(upper, dtype=float).ravel(order="F"), (size,))
        self._constraints.append((expression, lower.copy(), upper.copy()))

    def equal(self, left: casadi.SX, right: Any) -> None:
        """Add ``left == right``."""
        self.constrain(left - right, 0.0, 0.0)

    def add_cost(self, term: casadi.SX) -> None:
        self._cost = self._cost + term

    def build(
        self,
        *,
        solver: str,
        options: Mapping[str, Any],
        name: str,
        sqp: "SqpSettings | None" = None,
        state_blocks: Sequence[str] = (),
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
        """
        x = casadi.vertcat(*[casadi.vec(b.symbol) for b in self._variables])
        p = casadi.vertcat(*[casadi.vec(b.symbol) for b in self._parameters])
        g = casadi.vertcat(*[c[0] for c in self._constraints])
        lbg = np.concatenate([c[1] for c in self._constraints])
        ubg = np.concatenate([c[2] for c in self._constraints])
        problem = {"x": x, "p": p, "f": self._cost, "g": g}
        common = dict(
            name=name,
            variables={b.name: b for b in self._variables},
            parameters={b.name: b for b in self._parameters},
            n_x=self._n_x,
            n_p=self._n_p,
            lbg=lbg,
            ubg=ubg,
            problem=problem,
        )
        if solver in SQP_SOLVERS:
            from layered_locomotion.centroidal.sqp import SqpSettings, SqpSolver

            settings = sqp if sqp is not None else SqpSettings()
            if solver == "sqp_rti":
                settings = replace(settings, max_iterations=1)
            states = _stage_states(self._variables, state_blocks) if state_blocks else None
            backend = SqpSolver(name=name, problem=problem, lbg=lbg, ubg=ubg, settings=settings, states=states)
            return CompiledNlp(function=None, sqp=backend, **common)
        try:
            function = casadi.nlpsol(name, solver, problem, dict(options))
        except RuntimeError as error:
            raise ConfigError(f"cannot create solver {solver!r} with options {dict(options)}: {error}") from None
        return CompiledNlp(function=function, **common)


SQP_SOLVERS = ("sqp", "sqp_rti")
"""Solver names served by :class:`~layered_locomotion.centroidal.sqp.SqpSolver`."""


def _stage_states(blocks: list[_Block], names: Sequence[str]) -> list[np.ndarray]:
    selected = [b for b in blocks if b.name in names or b.name.split("/")[0] in names]
    if not selected:
        raise ConfigError(f"no variable block matches the state blocks {list(names)}")
    columns = {b.shape[1] for b in selected}
    if len(columns) != 1:
        raise ConfigError(f"state blocks {[b.name for b in selected]} have different numbers of columns")
    stages = []
    for k in range(columns.pop()):
        stages.append(np.concatenate([b.offset + b.shape[0] * k + np.arange(b.shape[0]) for b in selected]))
    return stages


@dataclass
class NlpResult:
    """Solution of one solve: variable name -> value, the stats, and the raw
    primal/dual vectors for warm starting."""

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
        problem: dict[str, Any] | None = None,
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

    @property
    def n_g(self) -> int:
        return len(self.lbg)

    def pack_parameters(self, values: Mapping[str, Any]) -> np.ndarray:
        missing = set(self.parameters) - set(values)
        if missing:
            raise KeyError(f"missing parameter values: {sorted(missing)}")
        out = np.empty(self.n_p)
        for name, block in self.parameters.items():
            array = np.asarray(values[name], dtype=float)
            if array.size != block.shape[0] * block.shape[1]:
                raise ValueError(f"parameter {name}: expected shape {block.shape}, got {array.shape}")
            out[block.offset : block.offset + array.size] = np.reshape(array, block.shape).ravel(order="F")
        return out

    def pack_variables(self, values: Mapping[str, Any], *, default: float = 0.0) -> np.ndarray:
        out = np.full(self.n_x, default)
        for name, value in values.items():
            block = self.variables[name]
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

    def solve(
        self,
        parameters: Mapping[str, Any],
        *,
        initial_x: np.ndarray,
        lam_g: np.ndarray | None = None,
        lam_x: np.ndarray | None = None,
    ) -> NlpResult:
        """Solve; raise :class:`SolverError` if the solver does not report success."""
        if self.sqp is not None:
            return self._solve_sqp(parameters, initial_x=initial_x, lam_g=lam_g)
        arguments: dict[str, Any] = {
            "x0": initial_x,
            "p": self.pack_parameters(parameters),
            "lbg": self.lbg,
            "ubg": self.ubg,
        }
        if lam_g is not None:
            arguments["lam_g0"] = lam_g
        if lam_x is not None:
            arguments["lam_x0"] = lam_x
        began = time.perf_counter()
        try:
            raw = self.function(**arguments)
        except RuntimeError as error:  # CasADi raises on internal errors
            raise SolverError(str(error).splitlines()[0], problem=self.name, status="exception") from None
        elapsed = time.perf_counter() - began
        stats = self.function.stats()
        status = str(stats.get("return_status", stats.get("success", "unknown")))
        x = np.asarray(raw["x"]).ravel()
        solver_stats = SolverStats(
            success=bool(stats.get("success", False)) and bool(np.all(np.isfinite(x))),
            status=status,
            iterations=int(stats.get("iter_count", -1)),
            solve_time_s=elapsed,
            cost=float(raw["f"]),
        )
        if not solver_stats.success:
            raise SolverError("solver did not converge", problem=self.name, status=status)
        return NlpResult(
            values=self.unpack_variables(x),
            stats=solver_stats,
            x=x,
            lam_g=np.asarray(raw["lam_g"]).ravel(),
            lam_x=np.asarray(raw["lam_x"]).ravel(),
        )

    def _solve_sqp(self, parameters: Mapping[str, Any], *, initial_x: np.ndarray, lam_g: np.ndarray | None) -> NlpResult:
        assert self.sqp is not None
        p = self.pack_parameters(parameters)
        if not np.all(np.isfinite(p)):
            raise SolverError("non-finite parameter values", problem=self.name, status="non_finite_parameters")
        began = time.perf_counter()
        try:
            output = self.sqp.solve(p, x0=initial_x, lam_g0=lam_g)
        except RuntimeError as error:
            if isinstance(error, SolverError):
                raise
            raise SolverError(str(error).splitlines()[0], problem=self.name, status="exception") from None
        elapsed = time.perf_counter() - began
        stats = SolverStats(
            success=True,
            status=output.status,
            iterations=output.iterations,
            solve_time_s=elapsed,
            cost=output.cost,
        )
        return NlpResult(
            values=self.unpack_variables(output.x),
            stats=stats,
            x=output.x,
            lam_g=output.lam_g,
            lam_x=np.zeros(self.n_x),
        )
