"""The interface of the QP solvers behind the SQP, and their registry.

Every backend solves ``min ½ xᵀHx + gᵀx s.t. lba <= A x <= uba`` for QPs of
one fixed structure (sizes, sparsity, equality rows), created once per SQP
and called at every iteration. Multipliers follow CasADi's sign convention
(``H x + g + Aᵀλ = 0``: positive on an active upper bound, negative on an
active lower bound), so the SQP does the same whatever the backend.

A backend declares what it needs of the SQP:

* ``dense``: the QP data as dense NumPy arrays (the SQP then linearises with
  :mod:`~layered_locomotion.centroidal.dense_qp` and passes the Hessian's
  Cholesky factor); otherwise CasADi sparse matrices;
* ``structured``: the stage-wise layout (``QpShape.stages``) of an optimal
  control problem;
* ``warm_start``: whether ``lam_a0`` (or the previous solve) is used.

:func:`qp_backend` maps an ``mpc.sqp.qp_solver`` name to its class (one class per
backend: :class:`~layered_locomotion.centroidal.piqp_qp.PiqpQp`,
:class:`~layered_locomotion.centroidal.active_set_qp.ActiveSetQp`, and the
``casadi.conic`` plugins of :mod:`~layered_locomotion.centroidal.conic_qp`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar, Mapping, NamedTuple

import numpy as np

from layered_locomotion.exceptions import ConfigError


class QpResult(NamedTuple):
    """Result of one QP solve.

    Attributes:
        x: primal solution.
        lam_a: multipliers of the rows of ``A`` (CasADi convention).
        success: the solver reports an optimal solution.
        status: the solver's status name.
        iterations: solver iterations.
    """

    x: np.ndarray
    lam_a: np.ndarray
    success: bool
    status: str
    iterations: int


class StageDims(NamedTuple):
    """Stage-wise layout of an optimal control problem's QP (``structured`` backends).

    Attributes:
        horizon: number of intervals N (stages N + 1).
        nx, nu, ng: per stage, the states, controls and path rows.
    """

    horizon: int
    nx: list[int]
    nu: list[int]
    ng: list[int]


class QpShape(NamedTuple):
    """The fixed structure of the QPs an SQP solves.

    Attributes:
        n: variables.
        m: rows of ``A``.
        equality: (m,) True where a row's bounds are equal in every QP.
        hessian, constraints: CasADi sparsities of ``H`` (n × n) and ``A``
            (m × n); ``None`` for ``dense`` backends.
        stages: the stage-wise layout; ``None`` unless the backend is ``structured``.
    """

    n: int
    m: int
    equality: np.ndarray
    hessian: Any = None
    constraints: Any = None
    stages: StageDims | None = None


class QpBackend(ABC):
    """A persistent QP solver for QPs of one :class:`QpShape`."""

    name: ClassVar[str]
    """The ``mpc.sqp.qp_solver`` value that selects this backend."""
    dense: ClassVar[bool] = False
    structured: ClassVar[bool] = False
    warm_start: ClassVar[bool] = False

    @classmethod
    @abstractmethod
    def create(cls, shape: QpShape, *, name: str, options: Mapping[str, Any]) -> "QpBackend":
        """The solver for QPs of ``shape``; ``name``: the problem's (for the
        solver's own messages); ``options``: ``mpc.sqp.qp_options``.

        Raises:
            ConfigError: unknown or invalid options.
        """

    @abstractmethod
    def solve(
        self,
        *,
        h: Any,
        g: Any,
        a: Any,
        lba: np.ndarray,
        uba: np.ndarray,
        lam_a0: np.ndarray | None = None,
        factor: np.ndarray | None = None,
    ) -> QpResult:
        """Solve one QP of this shape. ``lam_a0``: multipliers to warm-start
        from (``warm_start`` backends); ``factor``: the lower Cholesky factor of
        ``h`` when the caller has it (``dense`` backends may use it)."""


def qp_backend(name: str) -> type[QpBackend]:
    """The backend class registered as ``name``.

    Raises:
        ConfigError: unknown name (the message lists the known ones).
    """
    backends = _backends()
    if name not in backends:
        raise ConfigError(f"unknown QP solver {name!r}; one of {', '.join(backends)}", path="mpc.sqp.qp_solver")
    return backends[name]


def _backends() -> Mapping[str, type[QpBackend]]:
    # Imported here: the backends' modules import this one for the base class.
    from layered_locomotion.centroidal.active_set_qp import ActiveSetQp
    from layered_locomotion.centroidal.conic_qp import CONIC_BACKENDS
    from layered_locomotion.centroidal.piqp_qp import PiqpQp

    return {backend.name: backend for backend in (PiqpQp, ActiveSetQp, *CONIC_BACKENDS)}
