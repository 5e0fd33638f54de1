"""``casadi.conic`` plugins as SQP QP backends: one class per plugin, each
with this package's default options (silent output, the plugin's warm start),
merged under the user's ``mpc.sqp.qp_options``."""

from __future__ import annotations

from typing import Any, ClassVar, Mapping

import casadi
import numpy as np

from layered_locomotion.centroidal.qp_backend import QpBackend, QpResult, QpShape
from layered_locomotion.exceptions import ConfigError


class ConicQp(QpBackend):
    """A ``casadi.conic`` QP solver created once for QPs of one shape.

    Args:
        name: problem name (the CasADi Function's name is ``<name>_qp``).
        shape: the QPs' structure (sparsities required).
        options: merged over :meth:`default_options`.
    """

    plugin: ClassVar[str]
    """The ``casadi.conic`` plugin name."""

    def __init__(self, *, name: str, shape: QpShape, options: Mapping[str, Any]) -> None:
        qp_options = merge_options({"error_on_fail": False, **self.default_options(shape)}, options)
        try:
            self._conic = casadi.conic(
                f"{name}_qp", self.plugin, {"h": shape.hessian, "a": shape.constraints}, qp_options
            )
        except RuntimeError as error:
            raise ConfigError(
                f"cannot create QP solver {self.plugin!r} with options {qp_options}: {error}",
                path="mpc.sqp.qp_options",
            ) from None

    @classmethod
    def create(cls, shape: QpShape, *, name: str, options: Mapping[str, Any]) -> "ConicQp":
        return cls(name=name, shape=shape, options=options)

    def default_options(self, shape: QpShape) -> dict[str, Any]:
        """The plugin's options before the user's (none by default)."""
        return {}

    def solve(self, *, h, g, a, lba: np.ndarray, uba: np.ndarray, lam_a0: np.ndarray | None = None,
              factor: np.ndarray | None = None) -> QpResult:
        solution = self._conic(h=h, g=g, a=a, lba=lba, uba=uba, lam_a0=lam_a0)
        stats = self._conic.stats()
        return QpResult(
            x=np.asarray(solution["x"]).ravel(),
            lam_a=np.asarray(solution["lam_a"]).ravel(),
            success=bool(stats.get("success", False)),
            status=str(stats.get("return_status", "unknown")),
            iterations=int(stats.get("iter_count", -1)),
        )


class ProxqpQp(ConicQp):
    """ProxQP (proximal augmented Lagrangian) through ``casadi.conic``."""

    name = plugin = "proxqp"


class HpipmQp(ConicQp):
    """HPIPM (stage-wise Riccati interior point) on the layout detected from the problem."""

    name = plugin = "hpipm"
    structured = True

    def default_options(self, shape: QpShape) -> dict[str, Any]:
        stages = shape.stages
        if stages is None:
            raise ConfigError("QP solver 'hpipm' needs the problem's stages", path="mpc.sqp.qp_solver")
        return dict(N=stages.horizon, nx=stages.nx, nu=stages.nu, ng=stages.ng,
                    hpipm={"mode": "balance", "iter_max": 100})


class OsqpQp(ConicQp):
    """OSQP (ADMM), warm-started from the previous primal and dual solution."""

    name = plugin = "osqp"
    warm_start = True

    def default_options(self, shape: QpShape) -> dict[str, Any]:
        return dict(osqp={"verbose": False}, warm_start_primal=True, warm_start_dual=True)


class QpoasesQp(ConicQp):
    """qpOASES (online active set)."""

    name = plugin = "qpoases"

    def default_options(self, shape: QpShape) -> dict[str, Any]:
        return dict(printLevel="none")


class DaqpQp(ConicQp):
    """DAQP (dual active set)."""

    name = plugin = "daqp"


class QrqpQp(ConicQp):
    """CasADi's own active-set QP solver."""

    name = plugin = "qrqp"

    def default_options(self, shape: QpShape) -> dict[str, Any]:
        return dict(print_iter=False, print_header=False)


class HighsQp(ConicQp):
    """HiGHS."""

    name = plugin = "highs"

    def default_options(self, shape: QpShape) -> dict[str, Any]:
        return dict(highs={"output_flag": False})


CONIC_BACKENDS: tuple[type[ConicQp], ...] = (ProxqpQp, HpipmQp, OsqpQp, QpoasesQp, DaqpQp, QrqpQp, HighsQp)


def merge_options(base: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    """``extra`` merged into ``base``, recursively for nested mappings."""
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_options(dict(out[key]), value)
        else:
            out[key] = value
    return out
