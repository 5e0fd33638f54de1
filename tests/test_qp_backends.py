"""The SQP's QP backends: one class per name, declared capabilities, and the
same solution of one small QP from each."""

from __future__ import annotations

import typing

import casadi
import numpy as np
import pytest

from layered_locomotion.centroidal.mpc_config import SqpOptionsConfig
from layered_locomotion.centroidal.qp_backend import QpShape, qp_backend
from layered_locomotion.exceptions import ConfigError

NAMES = typing.get_args(SqpOptionsConfig.model_fields["qp_solver"].annotation)

# min ½ xᵀHx + gᵀx  s.t.  x0 + x1 = 1 (equality), 0 <= x0 <= 0.2, x1 - x2 >= -0.5
H = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.0, 0.0, 2.0]])
G = np.array([1.0, -2.0, 0.5])
A = np.array([[1.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, -1.0]])
LOWER = np.array([1.0, 0.0, -0.5])
UPPER = np.array([1.0, 0.2, np.inf])


def test_every_configurable_name_has_its_backend():
    assert NAMES and all(qp_backend(name).name == name for name in NAMES)
    assert len({qp_backend(name) for name in NAMES}) == len(NAMES)  # one class each
    assert qp_backend("active_set").dense and qp_backend("active_set").warm_start
    assert qp_backend("hpipm").structured and not qp_backend("piqp").dense
    assert [name for name in NAMES if qp_backend(name).dense] == ["active_set"]
    assert [name for name in NAMES if qp_backend(name).structured] == ["hpipm"]


def test_an_unknown_name_lists_the_known_ones():
    with pytest.raises(ConfigError, match="active_set") as error:
        qp_backend("simplex")
    assert error.value.path == "mpc.sqp.qp_solver"


def test_a_structured_backend_needs_the_stages():
    shape = QpShape(n=3, m=3, equality=LOWER == UPPER, hessian=casadi.DM(H).sparsity(), constraints=casadi.DM(A).sparsity())
    with pytest.raises(ConfigError, match="stages"):
        qp_backend("hpipm").create(shape, name="small", options={})


@pytest.mark.parametrize("name", [n for n in NAMES if n != "hpipm"])
def test_every_backend_solves_the_same_qp(name):
    backend = qp_backend(name)
    equality = LOWER == UPPER
    if backend.dense:
        shape = QpShape(n=3, m=3, equality=equality)
        data = {"h": H, "g": G, "a": A}
    else:
        shape = QpShape(n=3, m=3, equality=equality, hessian=casadi.DM(H).sparsity(),
                        constraints=casadi.DM(A).sparsity())
        data = {"h": casadi.DM(H), "g": G, "a": casadi.DM(A)}
    solver = backend.create(shape, name="small", options={})
    result = solver.solve(**data, lba=LOWER, uba=UPPER, lam_a0=np.zeros(3))
    assert result.success, result.status
    # OSQP (ADMM) stops at its default eps_abs = 1e-3; the others solve to ~1e-8.
    tolerance = 2e-3 if name == "osqp" else 1e-5
    # On the equality the cost in x0 is 5/2 x0² + x0 + const: x0 = -0.2 clipped to its
    # lower bound 0, x1 = 1, x2 from its own cost (row 3 inactive).
    assert result.x == pytest.approx([0.0, 1.0, -0.25], abs=tolerance)
    # Stationarity in CasADi's sign convention: H x + g + Aᵀ λ = 0, λ < 0 on a lower bound.
    assert H @ result.x + G + A.T @ result.lam_a == pytest.approx(np.zeros(3), abs=10 * tolerance)
    assert result.lam_a == pytest.approx([-1.0, -1.0, 0.0], abs=10 * tolerance)
