"""PIQP as the QP solver of the SQP, called directly (not through ``casadi.conic``).

PIQP (proximal interior point, sparse LDLᵀ) keeps its symbolic factorisation
between calls: the QPs of one MPC have a fixed sparsity, so after the first
``setup`` every solve is an ``update`` with new values only. The QP arrives in
CasADi's form ``min ½ xᵀHx + gᵀx s.t. lba <= A x <= uba`` and is split once
into PIQP's ``A x = b`` (rows with equal bounds, fixed by the NLP) and
``h_l <= G x <= h_u``; only the upper triangle of ``H`` is passed.

Multipliers follow CasADi's sign convention (``∇f + Aᵀλ = 0``: positive on an
active upper bound, negative on an active lower bound) so the SQP can swap QP
solvers without changing anything else.
"""

from __future__ import annotations

from typing import Any, Mapping

import casadi
import numpy as np

from layered_locomotion.centroidal.qp_backend import QpBackend, QpResult, QpShape
from layered_locomotion.exceptions import ConfigError


class _CscSelection:
    """Picks a fixed subset of a CasADi CCS matrix's nonzeros as a SciPy CSC
    matrix with renumbered rows (same column order, rows stay sorted). The
    matrix object is built once and its values overwritten at each call
    (constructing a SciPy matrix costs about a millisecond)."""

    def __init__(self, sparsity: casadi.Sparsity, keep_entry: np.ndarray, new_row: np.ndarray, n_rows: int) -> None:
        import scipy.sparse

        colind = np.asarray(sparsity.colind())
        rows = np.asarray(sparsity.row())
        n_cols = sparsity.size2()
        column = np.repeat(np.arange(n_cols), np.diff(colind))
        self.entries = np.flatnonzero(keep_entry)
        indices = new_row[rows[self.entries]].astype(np.int32)
        counts = np.bincount(column[self.entries], minlength=n_cols)
        indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
        self._matrix = scipy.sparse.csc_matrix(
            (np.zeros(len(self.entries)), indices, indptr), shape=(n_rows, n_cols)
        )

    def matrix(self, nonzeros: np.ndarray):
        np.take(nonzeros, self.entries, out=self._matrix.data)
        return self._matrix


class PiqpQp(QpBackend):
    """Persistent PIQP solver for QPs of one fixed sparsity (sparse, no warm start).

    Args:
        hessian: sparsity of ``H`` (symmetric, n × n).
        constraints: sparsity of ``A`` (m × n).
        equality: (m,) True where the row's bounds are equal in every QP.
        options: PIQP settings by name (e.g. ``{eps_abs: 1.0e-6, max_iter: 100}``).
    """

    def __init__(
        self,
        *,
        hessian: casadi.Sparsity,
        constraints: casadi.Sparsity,
        equality: np.ndarray,
        options: Mapping[str, Any],
    ) -> None:
        try:
            import piqp
        except ImportError:  # pragma: no cover - piqp is a dependency
            raise ConfigError("qp_solver 'piqp' needs the 'piqp' package (pip install piqp)", path="mpc.sqp.qp_solver") from None
        self._piqp = piqp
        self.n = hessian.size1()
        self.m = constraints.size1()
        self.equality = np.asarray(equality, bool)
        h_rows = np.asarray(hessian.row())
        h_cols = np.repeat(np.arange(self.n), np.diff(np.asarray(hessian.colind())))
        self._upper = _CscSelection(hessian, h_rows <= h_cols, np.arange(self.n), self.n)
        a_rows = np.asarray(constraints.row())
        eq_rows = np.flatnonzero(self.equality)
        in_rows = np.flatnonzero(~self.equality)
        renumber_eq = np.full(self.m, -1)
        renumber_eq[eq_rows] = np.arange(len(eq_rows))
        renumber_in = np.full(self.m, -1)
        renumber_in[in_rows] = np.arange(len(in_rows))
        self._eq = _CscSelection(constraints, self.equality[a_rows], renumber_eq, len(eq_rows))
        self._in = _CscSelection(constraints, ~self.equality[a_rows], renumber_in, len(in_rows))
        self._solver = piqp.SparseSolver()
        settings = self._solver.settings
        settings.verbose = False
        for name, value in options.items():
            if not hasattr(settings, name) or name.startswith("_"):
                raise ConfigError(f"unknown PIQP setting {name!r}", path=f"mpc.sqp.qp_options.{name}")
            try:
                setattr(settings, name, value)
            except (TypeError, ValueError) as error:
                raise ConfigError(f"PIQP setting {name!r}: {error}", path=f"mpc.sqp.qp_options.{name}") from None
        self._set_up = False

    name = "piqp"

    @classmethod
    def create(cls, shape: QpShape, *, name: str, options: Mapping[str, Any]) -> "PiqpQp":
        return cls(hessian=shape.hessian, constraints=shape.constraints, equality=shape.equality, options=options)

    def solve(
        self, *, h: casadi.DM, g: Any, a: casadi.DM, lba: np.ndarray, uba: np.ndarray,
        lam_a0: np.ndarray | None = None, factor: np.ndarray | None = None,
    ) -> QpResult:
        """Solve ``min ½ xᵀHx + gᵀx s.t. lba <= A x <= uba`` (``h``, ``a`` with
        the sparsities given at construction). ``lam_a0`` and ``factor`` are
        unused: an interior point does not warm-start, and the data is sparse."""
        h_nz = np.asarray(h.nonzeros(), float)
        a_nz = np.asarray(a.nonzeros(), float)
        gradient = np.asarray(g, float).ravel()
        lba = np.asarray(lba, float)
        uba = np.asarray(uba, float)
        eq, ineq = self.equality, ~self.equality
        arguments = dict(
            P=self._upper.matrix(h_nz),
            c=gradient,
            A=self._eq.matrix(a_nz),
            b=lba[eq],
            G=self._in.matrix(a_nz),
            h_l=lba[ineq],
            h_u=uba[ineq],
        )
        if self._set_up:
            self._solver.update(**arguments)
        else:
            self._solver.setup(**arguments)
            self._set_up = True
        status = self._solver.solve()
        result = self._solver.result
        lam_a = np.empty(self.m)
        lam_a[eq] = np.asarray(result.y).ravel()
        lam_a[ineq] = np.asarray(result.z_u).ravel() - np.asarray(result.z_l).ravel()
        return QpResult(
            x=np.asarray(result.x, float).ravel(),
            lam_a=lam_a,
            success=status == self._piqp.PIQP_SOLVED,
            status=status.name if hasattr(status, "name") else str(status),
            iterations=int(result.info.iter),
        )
