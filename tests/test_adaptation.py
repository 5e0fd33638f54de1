"""The adaptation law: its sign makes V non-increasing and θ̂ converge; the
stable MPC's estimate moves to a constant unknown force in closed loop."""

from __future__ import annotations

import numpy as np

from layered_locomotion.centroidal.stability import adaptation_update, adaptive_feedback, tracking_errors
from layered_locomotion.experiments.adaptation import base_config
from layered_locomotion.experiments.common import run_config_dict
from layered_locomotion.messages import GRAVITY


def simulate_feedback(gain_sign: float, *, seconds: float = 40.0, dt: float = 1e-3):
    """Point mass under u = u_n (ν = 0) with a constant unknown θ (per unit mass)."""
    k1, k2 = np.full(3, 0.5), np.full(3, 1.0)
    theta = np.array([1.5, -0.7, 0.3])
    p, v, theta_hat = np.zeros(3), np.zeros(3), np.zeros(3)
    reference = np.array([0.1, 0.0, 0.0])
    lyapunov = []
    for _ in range(int(seconds / dt)):
        errors = tracking_errors(p, v, reference, np.zeros(3), k1)
        u = adaptive_feedback(errors, np.zeros(3), theta_hat, k1, k2)
        lyapunov.append(errors.z1 @ errors.z1 + errors.z2 @ errors.z2 + (theta - theta_hat) @ (theta - theta_hat))
        acceleration = u + GRAVITY + theta
        p, v = p + dt * v, v + dt * acceleration
        theta_hat = adaptation_update(theta_hat, gain_sign * errors.z2, elapsed_s=dt)
    return theta, theta_hat, np.array(lyapunov), p - reference


def test_adaptation_sign_converges_and_v_decreases():
    theta, theta_hat, lyapunov, error = simulate_feedback(+1.0)
    np.testing.assert_allclose(theta_hat, theta, atol=0.02)
    assert np.linalg.norm(error) < 0.01
    # V̇ = 2(−z1ᵀk1z1 − z2ᵀk2z2 + z1ᵀz2) ≤ 0 for these gains (k1 k2 > 1/4): V never grows
    # beyond integration error.
    assert np.all(np.diff(lyapunov) <= 1e-9)


def test_opposite_sign_diverges():
    theta, theta_hat, lyapunov, error = simulate_feedback(-1.0, seconds=20.0)
    assert np.linalg.norm(theta_hat - theta) > np.linalg.norm(theta)
    assert lyapunov[-1] > 10 * lyapunov[0]


def test_stable_mpc_estimate_converges_to_the_unknown_force_when_predicted_with():
    """The paper's claim holds for the ablation that predicts with θ̂ (the
    faithful prediction without it undoes the compensation: docs/experiments.md)."""
    force = [0.1 * 56.7 * 9.81, 0.0, 0.0]
    result = run_config_dict(base_config("stable_predict_estimate", force=force, duration_s=6.0))
    assert result.completed
    theta_hat = result.log["mpc/theta_hat"]
    assert abs(theta_hat[-1, 0] - force[0]) < 0.1 * force[0]
    assert np.linalg.norm(theta_hat[-1, 1:]) < 0.1 * force[0]
    error = np.linalg.norm(result.log["com"] - result.log["com_reference"], axis=1)[1:]
    assert np.max(error) < 0.1  # bounded CoM error
