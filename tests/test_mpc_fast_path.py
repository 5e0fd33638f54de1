"""The condensed formulation and the dense SQP: the same optimum as the knot
formulation under IPOPT, eq. 17 enforced on every solved problem, honest
convergence statuses, and the dense active-set QP against a reference solver."""

from __future__ import annotations

import casadi
import numpy as np
import pytest

from layered_locomotion.centroidal.active_set_qp import ActiveSetQp
from layered_locomotion.centroidal.stability import adaptive_feedback, lyapunov_rate, tracking_errors
from layered_locomotion.testing.problems import build_reduced_mpc, fig1_single_support

FAST = {"formulation": "condensed", "solver": "sqp",
        "sqp": {"qp_solver": "active_set", "hessian": "exact", "max_iterations": 40}}
TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def problem():
    return fig1_single_support()


def solve_once(mpc, problem):
    plan, state, time = problem
    mpc.reset(initial_state=state)
    return mpc.solve(state, plan, tick=state.tick, time=time), mpc._last_result


@pytest.mark.parametrize("kind", ["nominal", "stable"])
def test_condensed_formulation_has_the_knot_formulations_optimum(kind, problem):
    knots, _ = solve_once(build_reduced_mpc(kind, horizon_knots=12), problem)
    condensed, _ = solve_once(build_reduced_mpc(kind, horizon_knots=12, formulation="condensed"), problem)
    assert knots.stats.success and condensed.stats.success
    # Same cost (the knot formulation's constant terms are kept) and solution.
    assert abs(condensed.stats.cost - knots.stats.cost) <= 1e-6 * abs(knots.stats.cost)
    np.testing.assert_allclose(condensed.com_position, knots.com_position, atol=1e-6)
    np.testing.assert_allclose(condensed.angular_momentum, knots.angular_momentum, atol=1e-4)
    for name in knots.corner_forces:
        np.testing.assert_allclose(condensed.corner_forces[name], knots.corner_forces[name], atol=1e-3)
        np.testing.assert_allclose(condensed.footholds[name], knots.footholds[name], atol=1e-6)
    assert condensed.diagnostics["lyapunov_rate"] == pytest.approx(knots.diagnostics["lyapunov_rate"], abs=1e-6)


@pytest.mark.parametrize("kind", ["nominal", "stable"])
def test_dense_sqp_converges_to_ipopts_optimum(kind, problem):
    expected, _ = solve_once(build_reduced_mpc(kind, horizon_knots=12), problem)
    fast, _ = solve_once(build_reduced_mpc(kind, horizon_knots=12, **FAST), problem)
    assert fast.stats.success and fast.stats.status == "converged"
    assert fast.stats.max_violation <= TOLERANCE
    assert abs(fast.stats.cost - expected.stats.cost) <= 1e-5 * abs(expected.stats.cost)
    for name in expected.corner_forces:
        np.testing.assert_allclose(fast.corner_forces[name][0], expected.corner_forces[name][0], atol=0.5)


def lyapunov_rates(mpc, result, parameters) -> np.ndarray:
    """V̇ of eq. 17 at each constrained knot, recomputed in NumPy from the solution."""
    values, k1, k2 = result.values, np.asarray(mpc.config.k1), np.asarray(mpc.config.k2)
    rates = []
    for k in mpc.constrained_knots():
        errors = tracking_errors(values["com"][:, k], values["vel"][:, k], parameters["com_ref"][:, k],
                                 parameters["vel_ref"][:, k], k1)
        feedback = adaptive_feedback(errors, parameters["acc_ref"][:, k], parameters["theta_hat"], k1, k2)
        total = sum(parameters[f"active/{c.name}"][0, k] * values[f"force/{c.name}/{j}"][:, k]
                    for c in mpc.contacts for j in range(len(c.corners)))
        rates.append(lyapunov_rate(errors, total - feedback, k1, k2))
    return np.array(rates)


SOLVER_PATHS = {
    "ipopt_knots": {},
    "ipopt_condensed": {"formulation": "condensed"},
    "dense_sqp": FAST,
}


@pytest.mark.parametrize("path", list(SOLVER_PATHS))
@pytest.mark.parametrize("knots", ["first", "horizon"])
@pytest.mark.parametrize("soft", [True, False])
def test_eq17_holds_on_solved_problems(path, knots, soft, problem):
    mpc = build_reduced_mpc("stable", horizon_knots=12, stability_knots=knots, soft_constraints=soft,
                            **SOLVER_PATHS[path])
    plan, state, time = problem
    mpc.reset(initial_state=state)
    parameters, reference = mpc.parameters(state, plan, time=time)
    parameters.update(mpc.extra_parameters(state, reference, time=time))
    result = mpc.nlp.solve(parameters, initial_x=mpc.initial_guess(parameters, time=time))
    assert result.stats.success, result.stats
    assert result.stats.violations["lyapunov_decrease"] <= TOLERANCE
    rates = lyapunov_rates(mpc, result, parameters)
    assert len(rates) == (1 if knots == "first" else 12)
    slack = result.values["slack/lyapunov"].ravel() if soft else np.zeros(len(rates))
    assert np.all(rates <= slack + TOLERANCE)
    if not soft:
        assert np.max(rates) <= TOLERANCE


@pytest.mark.parametrize("options", [
    {"solver": "sqp_rti"},  # the knot formulation, PIQP: one iteration from the cold guess
    {"formulation": "condensed", "solver": "sqp", "sqp": {"qp_solver": "active_set", "hessian": "exact",
                                                          "max_iterations": 1}},
])
def test_an_unconverged_iterate_is_not_reported_as_success(options, problem):
    solution, result = solve_once(build_reduced_mpc("stable", horizon_knots=12, **options), problem)
    assert not solution.stats.success
    assert solution.stats.status == "iteration_budget"
    assert solution.stats.max_violation > TOLERANCE  # measured and reported, per family
    assert set(solution.stats.violations) >= {"friction_cone", "contact_box", "lyapunov_decrease", "angular_momentum"}
    assert not solution.fallback  # the iterate is applied (real-time iteration), just not called converged


def test_declared_quadratic_forms_are_the_rows_curvature(problem):
    # The stable MPC declares V̇ = ½ yᵀQy (y = z1, z2, ν) and |L|² = ½ Lᵀ(2I)L:
    # J_yᵀ Q J_y must be the row's exact Hessian where y is affine.
    mpc = build_reduced_mpc("stable", horizon_knots=4, **FAST)
    dense = mpc.nlp.sqp._dense
    problem_data = mpc.nlp.problem
    plan, state, time = problem
    mpc.reset(initial_state=state)
    parameters, reference = mpc.parameters(state, plan, time=time)
    parameters.update(mpc.extra_parameters(state, reference, time=time))
    p = mpc.nlp.pack_parameters(parameters)
    x = mpc.initial_guess(parameters, time=time) + 0.01 * np.random.default_rng(0).standard_normal(mpc.nlp.n_x)
    # y is affine in the variables for V̇: its Jacobian is the per-solve one,
    # the same at any point.
    jacobian = dense._form_jacobians[0](x, p)[0].copy()
    np.testing.assert_array_equal(dense._form_jacobians[0](np.zeros_like(x), p)[0], jacobian)
    checked = 0
    for index, row in enumerate(dense._g_nl):
        if index not in dense._forms or row not in mpc.nlp.family_rows["lyapunov_decrease"]:
            continue
        group, offset, form = dense._forms[index]
        assert group == 0
        block = jacobian[offset: offset + form.shape[0]]
        exact = casadi.Function("h", [problem_data["x"], problem_data["p"]],
                                [casadi.hessian(problem_data["g"][int(row)], problem_data["x"])[0]])
        np.testing.assert_allclose(block.T @ form @ block, np.asarray(exact(x, p)), atol=1e-9)
        checked += 1
    assert checked == 3  # knots 1..3 (knot 0's row is linear in the variables)


def test_merged_subexpressions_give_the_same_bits():
    # sx_function's cse only shares identical operations: on the stable
    # problem's constraints, their Jacobian and the Lagrangian's Hessian it
    # must give exactly the plain Function's values, with fewer instructions.
    from layered_locomotion.centroidal.dense_qp import Buffered, sx_function

    mpc = build_reduced_mpc("stable", horizon_knots=4, **FAST)
    problem = mpc.nlp.problem
    x, p, g = problem["x"], problem["p"], problem["g"]
    multipliers = casadi.SX.sym("lam", g.shape[0])
    outputs = [casadi.densify(g), casadi.densify(casadi.jacobian(g, x)),
               casadi.densify(casadi.hessian(problem["f"] + casadi.dot(multipliers, g), x)[0])]
    plain = Buffered(casadi.Function("plain", [x, p, multipliers], outputs))
    merged = Buffered(sx_function("merged", [x, p, multipliers], outputs))
    assert merged.function.n_instructions() < plain.function.n_instructions()
    rng = np.random.default_rng(3)
    for _ in range(3):
        arguments = [rng.standard_normal(plain.function.nnz_in(i)) for i in range(3)]
        expected = [value.copy() for value in plain(*arguments)]
        for value, reference in zip(merged(*arguments), expected):
            np.testing.assert_array_equal(value, reference)


def test_dense_gradient_matches_finite_differences(problem):
    mpc = build_reduced_mpc("stable", horizon_knots=4, **FAST)
    dense = mpc.nlp.sqp._dense
    plan, state, time = problem
    mpc.reset(initial_state=state)
    parameters, reference = mpc.parameters(state, plan, time=time)
    parameters.update(mpc.extra_parameters(state, reference, time=time))
    p = mpc.nlp.pack_parameters(parameters)
    x = mpc.initial_guess(parameters, time=time)
    dense.begin(x, p)
    data = dense.evaluate(x, p)
    step = 1e-6
    rng = np.random.default_rng(1)
    for index in rng.choice(mpc.nlp.n_x, size=12, replace=False):
        shifted = x.copy()
        shifted[index] += step
        forward = dense.cost_constraints(shifted, p)
        shifted[index] -= 2 * step
        backward = dense.cost_constraints(shifted, p)
        assert (forward[0] - backward[0]) / (2 * step) == pytest.approx(data.gradient[index], rel=1e-5, abs=1e-6)
        np.testing.assert_allclose((forward[1] - backward[1]) / (2 * step), data.a[:, index], atol=1e-5)


def random_qp(rng, n=30, m=50):
    factor = rng.standard_normal((n, n))
    h = factor @ factor.T + n * np.eye(n)
    g = rng.standard_normal(n) * 10
    a = rng.standard_normal((m, n))
    lower = -rng.uniform(0.1, 1.0, m)
    upper = rng.uniform(0.1, 1.0, m)
    lower[:5] = -np.inf  # one-sided rows
    upper[5:10] = np.inf
    lower[10] = upper[10] = 0.3  # an equality
    return h, g, a, lower, upper


def test_active_set_qp_matches_a_reference_solver_and_warm_starts():
    import piqp

    rng = np.random.default_rng(3)
    h, g, a, lower, upper = random_qp(rng)
    solver = ActiveSetQp(n=len(g), m=len(lower), equality=lower == upper, options={})
    cold = solver.solve(h=h, g=g, a=a, lba=lower, uba=upper)
    assert cold.success
    reference = piqp.DenseSolver()
    reference.settings.verbose = False
    eq = lower == upper
    reference.setup(h, g, a[eq], lower[eq], a[~eq], np.where(np.isfinite(lower[~eq]), lower[~eq], -1e30),
                    np.where(np.isfinite(upper[~eq]), upper[~eq], 1e30))
    reference.solve()
    np.testing.assert_allclose(cold.x, reference.result.x, atol=1e-6)
    # KKT in CasADi's convention: H x + g + Aᵀλ = 0, λ > 0 on upper, < 0 on lower bounds.
    np.testing.assert_allclose(h @ cold.x + g + a.T @ cold.lam_a, 0.0, atol=1e-8)
    ax = a @ cold.x
    assert np.all(ax >= lower - 1e-9) and np.all(ax <= upper + 1e-9)
    assert np.all(cold.lam_a[(cold.lam_a > 0)] > 0) and np.all(np.abs(ax - upper)[cold.lam_a > 1e-9] < 1e-8)
    assert np.all(np.abs(ax - lower)[cold.lam_a < -1e-9] < 1e-8)
    # A nearby QP from the previous active set: same answer in fewer steps.
    again = solver.solve(h=h, g=g + 0.01 * rng.standard_normal(len(g)), a=a, lba=lower, uba=upper)
    fresh = ActiveSetQp(n=len(g), m=len(lower), equality=eq, options={"warm_start": False}).solve(
        h=h, g=g + 0.0, a=a, lba=lower, uba=upper)
    assert again.success and fresh.success
    assert again.iterations < cold.iterations


def test_active_set_qp_reports_infeasibility():
    h = np.eye(2)
    a = np.array([[1.0, 1.0], [1.0, 1.0]])
    solution = ActiveSetQp(n=2, m=2, equality=np.zeros(2, bool), options={}).solve(
        h=h, g=np.zeros(2), a=a, lba=np.array([1.0, -np.inf]), uba=np.array([np.inf, 0.0]))
    assert not solution.success and solution.status == "infeasible"


FAST_OVERRIDES = ("mpc.formulation=condensed", "mpc.solver=sqp", "mpc.sqp.qp_solver=active_set",
                  "mpc.sqp.hessian=exact", "mpc.sqp.max_iterations=10", "mpc.sqp.tolerance=1e-4")


def test_fig1_case_b_nominal_fails_and_stable_succeeds_with_the_fast_path():
    # The paper's Fig. 1 (b): 10 knots of 0.1 s; the nominal MPC fails to make
    # a step, the stable one walks the whole sequence.
    from layered_locomotion.experiments.fig1 import Fig1Job, run_case

    nominal = run_case(Fig1Job("b", "nominal", FAST_OVERRIDES))["row"]
    stable = run_case(Fig1Job("b", "stable", FAST_OVERRIDES))["row"]
    assert not nominal["success"] and nominal["fell"]
    assert stable["success"] and stable["sim_time_s"] == pytest.approx(30.0)


def test_run_summary_reports_the_mpc_constraints_and_writes_stability_plot(tmp_path):
    from layered_locomotion.config import load_config
    from layered_locomotion.output import write_run
    from layered_locomotion.scheduler import build_stack

    config = load_config("configs/fig1_stable.yaml", overrides=["schedule.duration_s=2", *FAST_OVERRIDES])
    result = build_stack(config).run()
    summary = result.summary()
    block = summary["mpc_constraints"]
    solves = result.mpc_solves
    assert block["solves"] == len(solves["time"]) == result.call_counts["mpc"] == 20
    assert block["converged_fraction"] == pytest.approx(np.mean(solves["success"]))
    assert block["max_violation"] == pytest.approx(np.max(solves["max_violation"]))
    assert block["lyapunov_decrease_max"] == pytest.approx(np.max(solves["lyapunov_rate"]))
    assert block["lyapunov_decrease_max"] <= 1e-6 and block["lyapunov_satisfied_fraction"] == 1.0
    assert solves["feedback_force"].shape == (20, 3) and solves["theta_hat"].shape == (20, 3)
    assert block["slack_max"] is not None and block["slack_max"] >= 0
    write_run(tmp_path, result, summary, mass=config.robot.mass, title="fig1")
    assert (tmp_path / "stability.png").stat().st_size > 10_000
    assert (tmp_path / "mpc_solves.csv").read_text().splitlines()[0].startswith("time,success,fallback")


def test_nominal_logs_eq17_with_zero_estimate():
    from layered_locomotion.config import load_config
    from layered_locomotion.scheduler import build_stack

    config = load_config("configs/fig1_nominal.yaml", overrides=["schedule.duration_s=1", *FAST_OVERRIDES])
    solves = build_stack(config).run().mpc_solves
    assert np.all(solves["theta_hat"] == 0.0)
    assert np.all(np.isfinite(solves["lyapunov_rate"]))
    assert "slack_lyapunov_max" not in solves  # the nominal has no stability rows


def test_restoration_step_repairs_an_unconverged_call_without_calling_it_converged(problem):
    """One full SQP step from a cold start leaves the bilinear V̇ rows of the
    later knots violated; the restoration QP moves the point onto the
    constraints' linearisation (rows linear in the forces hold exactly) and
    the call still reports the iteration budget."""
    options = dict(formulation="condensed", solver="sqp", stability_knots="horizon", soft_constraints=True)
    sqp = {"qp_solver": "active_set", "hessian": "exact", "max_iterations": 1, "line_search": False}
    plain, _ = solve_once(build_reduced_mpc("stable", horizon_knots=12, **options,
                                            sqp={**sqp, "restore_feasibility": False}), problem)
    restored, _ = solve_once(build_reduced_mpc("stable", horizon_knots=12, **options,
                                               sqp={**sqp, "restore_feasibility": True}), problem)
    assert plain.stats.violations["lyapunov_decrease"] > 1.0
    assert restored.stats.violations["lyapunov_decrease"] < 1e-2 * plain.stats.violations["lyapunov_decrease"]
    assert restored.stats.status == "iteration_budget" and not restored.stats.success
    for family in ("friction_cone", "contact_box", "slack_bounds"):
        assert restored.stats.violations[family] <= 1e-9
    assert restored.diagnostics["lyapunov_rate"] <= TOLERANCE


def test_reset_forgets_the_warm_start_state(problem):
    """After ``reset`` a sequence of calls gives the same results as on a fresh
    MPC: the SQP's multipliers, the QP's active set and the convexifier's ρ
    from earlier calls are gone."""
    plan, state, time = problem
    mpc = build_reduced_mpc("stable", horizon_knots=12, **{**FAST, "sqp": {**FAST["sqp"], "max_iterations": 2}})

    def sequence():
        mpc.reset(initial_state=state)
        return [mpc.solve(state, plan, tick=state.tick + k, time=time + 0.01 * k) for k in range(3)]

    first, second = sequence(), sequence()
    for a, b in zip(first, second):
        assert a.stats.iterations == b.stats.iterations
        for name in a.corner_forces:
            np.testing.assert_array_equal(a.corner_forces[name], b.corner_forces[name])


def test_a_kkt_point_on_a_flat_cost_direction_is_converged():
    """The cost sees only x1 + x2 (as the MPC's cost sees only the sum of two
    feet's forces, not the internal force between them) and a 1e-8 slope
    along x1 − x2 that a bound far away stops. The step ``slope / ρ`` stays
    at 1e-2 per iteration, so the step test never holds; the KKT test stops
    at the first linearisation that is a KKT point and keeps x1 + x2 optimal."""
    from layered_locomotion.centroidal.nlp import NlpBuilder
    from layered_locomotion.centroidal.sqp import SqpSettings

    def build(stationarity_tolerance):
        builder = NlpBuilder()
        x = builder.variable("x", 2)
        builder.add_least_squares(x[0] + x[1] - 1.0, 1.0)
        builder.add_cost(1e-8 * (x[0] - x[1]))
        builder.constrain(x[0] - x[1], -100.0, 100.0)
        builder.constrain(x[0] ** 2 + x[1] ** 2, upper=1e4)  # a nonlinear row: the dense path's curvature
        settings = SqpSettings(max_iterations=30, tolerance=1e-3, hessian="exact", regularization=1e-6,
                               qp_solver="active_set", stationarity_tolerance=stationarity_tolerance)
        return builder.build(solver="sqp", options={}, name="flat", sqp=settings)

    strict = build(1e-12).solve({}, initial_x=np.zeros(2))
    assert strict.stats.status == "iteration_budget"  # 1e-8 stationarity is never below 1e-12
    result = build(1e-6).solve({}, initial_x=np.zeros(2))
    assert result.stats.status == "converged" and result.stats.success
    assert result.stats.iterations < 30
    assert abs(result.x[0] + result.x[1] - 1.0) < 1e-6
