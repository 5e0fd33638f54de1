"""The single-rigid-body prediction model (``mpc.model: single_rigid_body``):
its rotational dynamics against finite differences and Pinocchio, and the
stable MPC's constraints on problems recorded from the Aliengo trot."""

from __future__ import annotations

import casadi
import numpy as np
import pinocchio as pin
import pytest

from layered_locomotion.centroidal import mpc_base
from layered_locomotion.centroidal.prediction_model import SingleRigidBodyModel
from layered_locomotion.centroidal.rigid_body import (
    angular_velocity_rate,
    composite_inertia,
    euler_rates,
    euler_rotation,
    euler_to_rotation,
    quaternion_to_rotation,
    rotation_to_euler,
)
from layered_locomotion.config.stack import load_config
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.robots import load_robot
from layered_locomotion.scheduler.loop import build_layer, build_stack

pytestmark = pytest.mark.usefixtures("repo_cwd")

FLAT = "configs/aliengo_trot_flat.yaml"
RNG = np.random.default_rng(7)
EULER = np.array([0.15, -0.2, 2.5])
OMEGA = np.array([0.4, -0.3, 0.8])


def numeric(function, *arguments):
    symbols = [casadi.SX.sym(f"a{i}", *np.shape(a)) if np.ndim(a) else casadi.SX.sym(f"a{i}") for i, a in
               enumerate(arguments)]
    evaluate = casadi.Function("f", symbols, [function(*symbols)])
    return np.array(evaluate(*arguments), dtype=float).squeeze()


def test_euler_conversions_round_trip():
    rotation = euler_to_rotation(EULER)
    np.testing.assert_allclose(numeric(euler_rotation, EULER), rotation, atol=1e-12)
    np.testing.assert_allclose(rotation_to_euler(rotation), EULER, atol=1e-12)
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
    quaternion = pin.Quaternion(pin.SE3(rotation, np.zeros(3)).rotation).coeffs()  # (x, y, z, w)
    wxyz = np.array([quaternion[3], *quaternion[:3]])
    np.testing.assert_allclose(quaternion_to_rotation(wxyz), rotation, atol=1e-12)


def test_euler_rates_move_the_rotation_by_the_body_angular_velocity():
    # R(Θ + h Θ̇) ≈ R(Θ) exp(h [ω]×): the Euler rates are those of ω in the body frame.
    step = 1e-6
    rates = numeric(euler_rates, EULER, OMEGA)
    moved = euler_to_rotation(EULER + step * rates)
    expected = euler_to_rotation(EULER) @ pin.exp3(step * OMEGA)
    np.testing.assert_allclose(moved, expected, atol=1e-10)


def test_angular_momentum_rate_is_the_torque():
    # d/dt (R I ω) = τ: the rigid body's Euler dynamics conserve angular momentum up to the torque.
    inertia = np.array([[0.3, 0.01, -0.02], [0.01, 0.9, 0.03], [-0.02, 0.03, 1.0]])
    torque = np.array([2.0, -1.0, 0.5])
    step = 1e-6
    rates = numeric(euler_rates, EULER, OMEGA)
    omega_rate = numeric(lambda e, w, t: angular_velocity_rate(e, w, t, inertia), EULER, OMEGA, torque)

    def momentum(euler, omega):
        return euler_to_rotation(euler) @ inertia @ omega

    change = (momentum(EULER + step * rates, OMEGA + step * omega_rate)
              - momentum(EULER - step * rates, OMEGA - step * omega_rate)) / (2 * step)
    np.testing.assert_allclose(change, torque, atol=1e-6)


@pytest.fixture(scope="module")
def aliengo():
    return load_robot("aliengo")


def test_model_angular_momentum_matches_pinocchio_at_the_nominal_pose(aliengo):
    """The whole robot rotating rigidly at the nominal pose: Pinocchio's
    centroidal angular momentum equals R I ω of the composite inertia."""
    inertia = composite_inertia(aliengo)
    model = SingleRigidBodyModel(inertia=inertia / aliengo.mass)
    euler = casadi.DM(EULER)
    omega = casadi.DM(OMEGA)
    predicted = aliengo.mass * np.array(model.angular_momentum([euler, omega]), dtype=float).ravel()

    qpos = aliengo.nominal_configuration()
    rotation = euler_to_rotation(EULER)
    quaternion = pin.Quaternion(rotation).coeffs()
    qpos[3:7] = [quaternion[3], *quaternion[:3]]
    qvel = np.zeros(aliengo.nv)
    qvel[3:6] = OMEGA  # MuJoCo: the free joint's angular velocity in the body frame
    q, v = aliengo.mujoco_to_pinocchio(qpos, qvel)
    data = aliengo.pin_model.createData()
    momentum = pin.computeCentroidalMomentum(aliengo.pin_model, data, q, v)
    np.testing.assert_allclose(predicted, momentum.angular, rtol=1e-9, atol=1e-9)
    # ... and the inertia is the robot's, positive definite and not a point mass.
    assert np.all(np.linalg.eigvalsh(inertia) > 0.05)


def test_single_rigid_body_needs_a_simulator_that_measures_the_base():
    config = load_config("configs/fig1_stable.yaml", overrides=["mpc.model=single_rigid_body"])
    with pytest.raises(ConfigError, match="single_rigid_body"):
        build_stack(config)


@pytest.fixture(scope="module")
def recorded_trot():
    """MPC inputs of 1.2 s of the flat trot (stable MPC, single rigid body)."""
    calls = []
    original = mpc_base.OcpMpc.solve

    def recording(self, state, plan, *, tick, time):
        calls.append((state, plan, tick, time))
        return original(self, state, plan, tick=tick, time=time)

    overrides = ["schedule.duration_s=1.2", "mpc.model=single_rigid_body"]
    mpc_base.OcpMpc.solve = recording
    try:
        result = build_stack(load_config(FLAT, overrides=overrides)).run()
    finally:
        mpc_base.OcpMpc.solve = original
    assert result.success, result.error
    return overrides, calls


@pytest.mark.parametrize("formulation", ["knots", "condensed"])
def test_stable_constraints_hold_on_solved_single_rigid_body_problems(recorded_trot, formulation):
    overrides, calls = recorded_trot
    config = load_config(FLAT, overrides=[*overrides, "mpc.solver=ipopt", f"mpc.formulation={formulation}"])
    mpc = build_layer(config, "mpc")
    mpc.reset(initial_state=calls[0][0])
    solutions = [mpc.solve(state, plan, tick=tick, time=time) for state, plan, tick, time in calls[-20::4]]
    for solution in solutions:
        stats = solution.stats
        assert stats.success, stats.status
        assert stats.max_violation <= config.mpc.feasibility_tolerance
        # The η constraint is the rigid body's (roll, pitch, Euler rates) row family.
        assert "base_motion" in stats.violations and "angular_momentum" not in stats.violations
        assert solution.diagnostics["lyapunov_rate"] <= config.mpc.feasibility_tolerance
    # A trot keeps the base near level and the prediction says so.
    euler = mpc._last_result.values["euler"]
    assert np.max(np.abs(euler[:2])) < 0.2
