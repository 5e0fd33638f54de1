"""QP solvers of the whole-body controller, behind one interface.

The problem is ``min ½ xᵀ H x + gᵀ x`` s.t. ``E x = e``, ``l ≤ C x ≤ u``
(:class:`QpProblem`). :class:`PersistentProxQp` (``qp_solver: proxsuite``,
the default) keeps one ProxQP dense solver per problem size, warm-started;
:class:`QpsolversQp` hands each problem to any solver ``qpsolvers`` has
installed, from scratch (``C`` stacked as ``[C; −C] x ≤ [u; −l]``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Mapping, NamedTuple

import numpy as np

from layered_locomotion.wbc import portable_proxsuite
from layered_locomotion.wbc.qp_config import PROXSUITE, WholeBodyQpConfig

proxsuite = portable_proxsuite.load()  # bit-identical results between processes (see that module)

_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_WARM_START = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
_NO_GUESS = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS


def installed_qpsolvers() -> tuple[str, ...]:
    """Names of the solvers ``qpsolvers`` can call here (``qpsolvers.available_solvers``)."""
    import qpsolvers  # after portable_proxsuite.load(): qpsolvers imports proxsuite

    return tuple(qpsolvers.available_solvers)


class QpProblem:
    """The constraint and cost matrices of one solve (Pinocchio units).

    Rows: equalities = 6 floating-base rows, then the held rows of each stance
    contact; inequalities = 5 per stance corner (4 pyramid facets, the normal
    force), then one per joint torque.
    """

    def __init__(self, size: int, n_eq: int, n_in: int) -> None:
        self.hessian = np.zeros((size, size))
        self.gradient = np.zeros(size)
        self.eq_matrix = np.zeros((n_eq, size))
        self.eq_vector = np.zeros(n_eq)
        self.in_matrix = np.zeros((n_in, size))
        self.in_lower = np.zeros(n_in)
        self.in_upper = np.zeros(n_in)


class QpResult(NamedTuple):
    """How one solve went.

    Attributes:
        x: the solution, or ``None`` when the solver found none (or a non-finite one).
        status: the solver's status (ProxQP's ``PROXQP_SOLVED``, ``<solver>: solved``...).
        iterations: iterations used (0 when the solver does not report them).
    """

    x: np.ndarray | None
    status: str
    iterations: int


class QpBackend(ABC):
    """Solves :class:`QpProblem` s of one size, call after call."""

    @abstractmethod
    def solve(self, problem: QpProblem) -> QpResult:
        """The solution of ``problem``; may raise on bad input (the caller falls back)."""

    def forget(self) -> None:
        """Drop any warm start (after a solve raised)."""


def qp_backend(config: WholeBodyQpConfig, *, size: int, n_eq: int, n_in: int) -> QpBackend:
    """The backend ``config.qp_solver`` names, for problems of this size."""
    if config.qp_solver == PROXSUITE:
        return PersistentProxQp(size, n_eq, n_in, max_iterations=config.max_iterations, eps_abs=config.eps_abs)
    return QpsolversQp(config.qp_solver, options=config.qp_solver_options)


class PersistentProxQp(QpBackend):
    """A ProxQP dense solver kept across calls for problems of one size."""

    def __init__(self, size: int, n_eq: int, n_in: int, *, max_iterations: int, eps_abs: float) -> None:
        self.qp = proxsuite.proxqp.dense.QP(size, n_eq, n_in)
        self.qp.settings.eps_abs = eps_abs
        self.qp.settings.max_iter = max_iterations
        self.qp.settings.verbose = False
        self.initialized = False
        self._status_names: dict[object, str] = {}
        self._guess = None  # the initial_guess setting last given (a setter call per tick costs)

    def forget(self) -> None:
        self.initialized = False

    def solve(self, problem: QpProblem) -> QpResult:
        """A warm-started update keeps the old preconditioner; when the problem has
        changed enough for that solve to fail (ProxQP then sometimes reports a
        spurious primal infeasibility), it is solved once more from scratch with
        a fresh preconditioner before reporting a failure.
        """
        args = (
            problem.hessian,
            problem.gradient,
            problem.eq_matrix,
            problem.eq_vector,
            problem.in_matrix,
            problem.in_lower,
            problem.in_upper,
        )
        iterations = 0
        if self.initialized:
            if self._guess is not _WARM_START:
                self._set_guess(_WARM_START)
            self.qp.update(*args, update_preconditioner=False)
            x, status, iterations = self._run()
            if x is not None:
                return QpResult(x, status, iterations)
        self._set_guess(_NO_GUESS)
        self.qp.init(*args)
        x, status, more = self._run()
        self.initialized = x is not None  # never warm-start from a failed iterate
        return QpResult(x, status, iterations + more)

    def _set_guess(self, guess) -> None:
        if guess != self._guess:
            self.qp.settings.initial_guess = self._guess = guess

    def _run(self) -> tuple[np.ndarray | None, str, int]:
        qp = self.qp
        qp.solve()
        results = qp.results
        info = results.info
        code = info.status
        status = self._status_name(code)
        x = np.array(results.x)  # a copy: the solver overwrites its results on the next solve
        if code != _SOLVED or not np.isfinite(x).all():
            return None, status, int(info.iter)
        return x, status, int(info.iter)

    def _status_name(self, status) -> str:
        name = self._status_names.get(status)
        if name is None:  # str() of a pybind enum is slow: once per status
            name = self._status_names[status] = str(status).split(".")[-1]
        return name


class QpsolversQp(QpBackend):
    """Any ``qpsolvers`` solver, called on the whole problem every tick.

    Args:
        solver: a name in ``qpsolvers.available_solvers``.
        options: keyword arguments for that solver.
    """

    def __init__(self, solver: str, *, options: Mapping[str, object]) -> None:
        import qpsolvers

        self.solver = solver
        self.options = dict(options)
        self._qpsolvers = qpsolvers
        # A solver that takes only sparse matrices gets them as CSC (qpsolvers would convert, with a warning).
        self._sparse = solver in qpsolvers.sparse_solvers and solver not in qpsolvers.dense_solvers

    def solve(self, problem: QpProblem) -> QpResult:
        qpsolvers = self._qpsolvers
        # l ≤ C x ≤ u as G x ≤ h: every bound is finite (see the controller).
        inequalities = np.concatenate([problem.in_matrix, -problem.in_matrix])
        bounds = np.concatenate([problem.in_upper, -problem.in_lower])
        matrices = (problem.hessian, inequalities, problem.eq_matrix)
        if self._sparse:
            from scipy import sparse

            matrices = tuple(sparse.csc_matrix(m) for m in matrices)
        hessian, inequalities, equalities = matrices
        qp = qpsolvers.Problem(hessian, problem.gradient, inequalities, bounds, equalities, problem.eq_vector)
        solution = qpsolvers.solve_problem(qp, solver=self.solver, **self.options)
        x = solution.x
        if not solution.found or x is None or not np.all(np.isfinite(x)):
            return QpResult(None, f"{self.solver}: no solution", 0)
        return QpResult(np.asarray(x, dtype=float), f"{self.solver}: solved", 0)
