"""The SQP / real-time-iteration MPC solver against IPOPT: same optimum when
iterated to convergence, a standing-up closed loop in RTI mode, clear errors."""

from __future__ import annotations


import numpy as np
import pytest

from layered_locomotion.exceptions import SolverError
from layered_locomotion.experiments.common import run_config_dict
from layered_locomotion.experiments.fig1 import base_config
from layered_locomotion.registry import config_class
from layered_locomotion.testing.problems import REDUCED_ROBOT, build_reduced_mpc, fig1_single_support

ROBOT = REDUCED_ROBOT


@pytest.fixture(scope="module")
def problem():
    """A Fig. 1 problem (N = 12, Δ = 0.1 s) in single support: parameters and initial guess."""
    return fig1_single_support()


def build(kind: str, **options):
    return build_reduced_mpc(kind, horizon_knots=12, **options)


SQP_CASES = {
    # stable with proxqp: false infeasibility reports (docs/solvers.md)
    "nominal-proxqp": ("nominal", {"qp_solver": "proxqp", "qp_options": {"proxqp": {"eps_abs": 1e-9}}}),
    "nominal-piqp": ("nominal", {"qp_solver": "piqp", "qp_options": {"eps_abs": 1e-10, "eps_rel": 1e-10}}),
    # stable: converges only with the line search (linearly: a looser tolerance)
    "stable-piqp": ("stable", {"qp_solver": "piqp", "tolerance": 1e-5, "max_iterations": 200}),
    # the exact Hessian uses the QP's multipliers: checks their sign convention
    "nominal-piqp-exact": ("nominal", {"qp_solver": "piqp", "hessian": "exact",
                                       "qp_options": {"eps_abs": 1e-10, "eps_rel": 1e-10}}),
}


@pytest.mark.parametrize("case", list(SQP_CASES))
def test_sqp_converges_to_ipopt_optimum(case, problem):
    kind, sqp_options = SQP_CASES[case]
    plan, state, time = problem
    ipopt = build(kind)
    parameters, reference = ipopt.parameters(state, plan, time=time)
    parameters.update(ipopt.extra_parameters(state, reference, time=time))
    guess = ipopt.initial_guess(parameters, time=time)
    expected = ipopt.nlp.solve(parameters, initial_x=guess)
    sqp = build(kind, solver="sqp", sqp={"max_iterations": 40, "tolerance": 1e-8} | sqp_options)
    result = sqp.nlp.solve(parameters, initial_x=guess)
    assert result.stats.status == "converged"
    assert abs(result.stats.cost - expected.stats.cost) <= 1e-4 * abs(expected.stats.cost)
    np.testing.assert_allclose(result.x, expected.x, atol=1e-3)


def test_full_steps_leave_the_stable_problem_infeasible(problem):
    # Why the line search is on by default: without it the Gauss-Newton steps
    # on the bilinear V̇ rows never reach a feasible point.
    plan, state, time = problem
    mpc = build("stable", solver="sqp", sqp={"max_iterations": 30, "line_search": False})
    parameters, reference = mpc.parameters(state, plan, time=time)
    parameters.update(mpc.extra_parameters(state, reference, time=time))
    result = mpc.nlp.solve(parameters, initial_x=mpc.initial_guess(parameters, time=time))
    searched = build("stable", solver="sqp", sqp={"max_iterations": 100})
    good = searched.nlp.solve(parameters, initial_x=searched.initial_guess(parameters, time=time))
    violation = mpc.nlp.sqp._violation(result.x, mpc.nlp.pack_parameters(parameters))[1]
    violation_searched = searched.nlp.sqp._violation(good.x, searched.nlp.pack_parameters(parameters))[1]
    assert violation > 1.0 and violation_searched < 1e-4


def test_rti_closed_loop_keeps_the_robot_up():
    config = base_config("nominal", 12, 0.1)
    result = run_config_dict(config, overrides=("mpc.solver=sqp_rti", "schedule.duration_s=4"))
    assert result.completed and not result.fell
    assert result.fallbacks["mpc"] == 0
    com = result.log["com"]
    assert np.max(np.abs(com[:, 2] - 0.53)) < 0.02


def test_nan_parameters_raise_solver_error(problem):
    plan, state, time = problem
    mpc = build("nominal", solver="sqp_rti")
    parameters, _ = mpc.parameters(state, plan, time=time)
    guess = mpc.initial_guess(parameters, time=time)
    parameters["com0"] = np.array([np.nan, 0.0, 0.5])
    with pytest.raises(SolverError) as error:
        mpc.nlp.solve(parameters, initial_x=guess)
    assert error.value.problem == "nominal_mpc"


@pytest.mark.parametrize("qp_solver", ["proxqp", "piqp"])
def test_infeasible_qp_raises_solver_error(qp_solver):
    from layered_locomotion.centroidal.nlp import NlpBuilder
    from layered_locomotion.centroidal.sqp import SqpSettings

    builder = NlpBuilder()
    x = builder.variable("x", 2)
    p = builder.parameter("p", 1)
    builder.add_cost((x[0] - p) ** 2 + x[1] ** 2)
    builder.constrain(x[0] + x[1], lower=1.0)
    builder.constrain(x[0] + x[1], upper=0.0)
    nlp = builder.build(solver="sqp_rti", options={}, name="infeasible", sqp=SqpSettings(qp_solver=qp_solver))
    with pytest.raises(SolverError) as error:
        nlp.solve({"p": 1.0}, initial_x=np.zeros(2))
    assert error.value.status.startswith("qp_failed")


def test_config_rejects_unknown_solver_options():
    cls = config_class("mpc", "nominal")
    with pytest.raises(ValueError, match="max_iteratons"):
        cls(kind="nominal", solver="sqp", sqp={"max_iteratons": 3})
    with pytest.raises(ValueError, match="nlpsol options"):
        cls(kind="nominal", solver="sqp_rti", solver_options={"ipopt.print_level": 0})
    with pytest.raises(ValueError, match="sqp_rti"):
        cls(kind="nominal", solver="sqp_rti", sqp={"max_iterations": 5})
    with pytest.raises(ValueError, match="qp_solver"):
        cls(kind="nominal", solver="sqp", sqp={"qp_solver": "gurobi"})
    config = cls(kind="nominal", solver="sqp_rti", sqp={"qp_solver": "osqp"})
    assert config.sqp.qp_solver == "osqp" and config.nlpsol_options() == {}
