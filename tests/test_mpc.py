"""Both MPC variants on solved problems: cones, contact box, stability
constraints, warm start, and the fallback on a real solver failure."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from layered_locomotion.centroidal.stability import adaptive_feedback, lyapunov_rate, tracking_errors
from layered_locomotion.config.stack import config_from_dict
from layered_locomotion.messages import GRAVITY, CentroidalState
from layered_locomotion.testing.problems import REDUCED_ROBOT, build_reduced_mpc, fig1_single_support
from layered_locomotion.scheduler import Stack, build_stack, layer_context
from layered_locomotion.sim.centroidal import CentroidalSimulator
from layered_locomotion.testing.checks import max_contact_box_violation, max_cone_violation

ROBOT = REDUCED_ROBOT
MU = ROBOT.friction


@pytest.fixture(scope="module")
def walking():
    """The Fig. 1 plan and a measured state in the first single support."""
    return fig1_single_support()


def build(kind: str, **options):
    return build_reduced_mpc(kind, horizon_knots=10, **options)


@pytest.mark.parametrize("kind", ["nominal", "stable"])
def test_solution_respects_cones_and_contact_box(kind, walking):
    plan, state, time = walking
    mpc = build(kind)
    mpc.reset(initial_state=state)
    solution = mpc.step(state, plan, tick=state.tick, time=time)
    assert solution.stats.success and not solution.fallback
    assert max_cone_violation(solution, plan.contact_plan, time=time, mu=MU) <= 1e-6 * ROBOT.mass
    box = mpc.config
    assert max_contact_box_violation(
        solution, plan.contact_plan, time=time,
        lower=np.array(box.contact_box_lower), upper=np.array(box.contact_box_upper),
    ) <= 1e-6
    # The left foot is unloaded exactly at the knots the plan has it in the air, and
    # loaded by the optimiser once it has landed; the stance foot carries roughly the weight.
    knot_times = time + mpc.knot_dt * np.arange(mpc.horizon)
    swinging = np.array([not plan.contact_plan.is_active("left_foot", t) for t in knot_times])
    assert swinging[0] and not swinging[-1]  # the horizon holds the swing and the landing
    left_load = solution.corner_forces["left_foot"].sum(axis=1)[:, 2]  # (N,) [N]
    np.testing.assert_array_equal(left_load == 0.0, swinging)
    assert np.all(left_load[~swinging] > 0.1 * ROBOT.mass * 9.81)
    support = solution.corner_forces["right_foot"][0].sum(axis=0)[2]
    assert 0.5 * ROBOT.mass * 9.81 < support < 1.5 * ROBOT.mass * 9.81
    # The reported forces are the ones the predicted motion was integrated with
    # (explicit Euler of m v̇ = Σ f + m g): a mask applied to the reported forces
    # but not in the problem, or at other knots, breaks this.
    rates = ROBOT.mass * np.diff(solution.com_velocity, axis=0) / mpc.knot_dt
    totals = np.array([solution.total_force(k) for k in range(mpc.horizon)]) + ROBOT.mass * GRAVITY
    np.testing.assert_allclose(rates, totals, atol=1e-6 * ROBOT.mass * 9.81)
    # the left foot lands (t = 2 s, knot 8) inside the box around its next foothold
    assert np.linalg.norm(solution.footholds["left_foot"][:2] - [0.2, 0.08]) <= 0.05 * np.sqrt(2) + 1e-6


@pytest.mark.parametrize("knots", ["first", "horizon"])
@pytest.mark.parametrize("momentum", ["norm_bound", "contraction"])
def test_hard_stability_constraints_hold(walking, knots, momentum):
    plan, state, time = walking
    mpc = build("stable", soft_constraints=False, stability_knots=knots, angular_momentum_constraint=momentum,
                angular_momentum_bound=0.3)
    mpc.reset(initial_state=state)
    solution = mpc.step(state, plan, tick=state.tick, time=time)
    mass = ROBOT.mass
    reference = plan.com_trajectory.sample(time + 0.1 * np.arange(11))
    checked = range(1) if knots == "first" else range(10)
    for k in checked:
        errors = tracking_errors(solution.com_position[k], solution.com_velocity[k],
                                 reference.com_position[k], reference.com_velocity[k], mpc.k1)
        u_n = adaptive_feedback(errors, reference.com_acceleration[k], mpc.theta_hat, mpc.k1, mpc.k2)
        nu = solution.total_force(k) / mass - u_n
        assert lyapunov_rate(errors, nu, mpc.k1, mpc.k2) <= 1e-6
        following = np.linalg.norm(solution.angular_momentum[k + 1]) / mass
        if momentum == "norm_bound":
            assert following <= 0.3 + 1e-6
        else:
            assert following <= np.linalg.norm(solution.angular_momentum[k]) / mass + 1e-6
    assert solution.diagnostics["lyapunov_rate"] <= 1e-6


def test_warm_start_is_previous_solution_shifted_by_elapsed_knots(walking):
    plan, state, time = walking
    mpc = build("nominal")
    mpc.reset(initial_state=state)
    first = mpc.step(state, plan, tick=state.tick, time=time)
    parameters, _ = mpc.parameters(state, plan, time=time + 0.2)
    guess = mpc.nlp.unpack_variables(mpc.initial_guess(parameters, time=time + 0.2))
    np.testing.assert_allclose(guess["com"][:, 1:-2].T, first.com_position[3:])
    force = guess["force/right_foot/0"].T
    np.testing.assert_allclose(force[:-2] * ROBOT.mass, first.corner_forces["right_foot"][2:, 0])
    np.testing.assert_allclose(force[-1], force[-2])  # last knot repeated
    cold = build("nominal", warm_start=False)
    cold.step(state, plan, tick=state.tick, time=time)
    cold_guess = cold.nlp.unpack_variables(cold.initial_guess(parameters, time=time + 0.2))
    np.testing.assert_allclose(cold_guess["com"][:, 1:], parameters["com_ref"][:, 1:])


def test_real_solver_failure_returns_shifted_previous_solution(walking):
    plan, state, time = walking
    mpc = build("nominal")
    mpc.reset(initial_state=state)
    good = mpc.step(state, plan, tick=state.tick, time=time)
    # A corrupted measurement (NaN angular momentum) is refused before the solver runs.
    bad_state = replace(state, centroidal=glitched(state.centroidal), tick=state.tick + 100, time=time + 0.1)
    fallback = mpc.step(bad_state, plan, tick=bad_state.tick, time=bad_state.time)
    assert fallback.fallback and not fallback.stats.success
    assert fallback.stats.status == "non_finite_parameters"
    assert mpc.fallback_count == 1
    np.testing.assert_array_equal(fallback.corner_forces["right_foot"][0], good.corner_forces["right_foot"][1])
    np.testing.assert_array_equal(fallback.com_position[:-1], good.com_position[1:])


def glitched(centroidal: CentroidalState) -> CentroidalState:
    return replace(centroidal, angular_momentum=np.array([np.nan, 0.0, 0.0]))


class GlitchingSim(CentroidalSimulator):
    """Reports a corrupted angular momentum at the given measurement ticks."""

    glitch_ticks = {300, 400}

    def _measure(self, tick):
        state = super()._measure(tick)
        if tick in self.glitch_ticks:
            state = replace(state, centroidal=glitched(state.centroidal))
        return state


def test_loop_holds_the_last_finite_measurement_and_counts_it():
    # Two NaN measurements: without the hold the MPC fails on them (see the test
    # above); the loop gives every layer the previous measurement instead.
    config = config_from_dict({
        "planner": {"kind": "footsteps", "footsteps": "builtin:stand"},
        "mpc": {"kind": "nominal", "horizon_knots": 5, "knot_dt": 0.1},
        "wbc": {"kind": "passthrough"},
        "sim": {"kind": "centroidal"},
        "schedule": {"rates": {"planner": 10, "mpc": 10, "wbc": 1000, "sim": 1000}, "duration_s": 0.8},
    })
    built = build_stack(config)
    sim = GlitchingSim(config.sim, layer_context(config, "sim", np.random.default_rng(0)))
    stack = Stack(config=config, planner=built.planner, mpc=built.mpc, wbc=built.wbc, sim=sim)
    result = stack.run()
    assert result.completed and result.success
    assert result.fallbacks["mpc"] == 0
    assert result.held_measurements == {"planner": 2, "mpc": 2, "wbc": 2}
    assert result.call_counts["mpc"] == 8
    assert result.summary()["held_measurements"]["mpc"] == 2
    assert np.abs(result.log["com"][-1, 2] - 0.53) < 0.01
