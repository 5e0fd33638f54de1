"""Centroidal dynamics: CasADi and NumPy agree; the simulator integrates exactly."""

from __future__ import annotations

import casadi
import numpy as np

from layered_locomotion.centroidal.dynamics import NUMPY_OPS, casadi_ops, centroidal_derivative
from layered_locomotion.centroidal.friction import cone_violation, linearized_cone
from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import FloatingMassRobot
from layered_locomotion.config.scenario import ScenarioConfig
from layered_locomotion.messages import WbcCommand
from layered_locomotion.sim.centroidal import CentroidalSimulator
from layered_locomotion.sim.centroidal_config import CentroidalSimConfig
from layered_locomotion.testing.fakes import standing_plan


def test_casadi_and_numpy_dynamics_agree():
    rng = np.random.default_rng(3)
    n_corners = 8
    com_s = casadi.SX.sym("com", 3)
    momentum_s = casadi.SX.sym("h", 3)
    positions_s = [casadi.SX.sym(f"p{i}", 3) for i in range(n_corners)]
    forces_s = [casadi.SX.sym(f"f{i}", 3) for i in range(n_corners)]
    status_s = [casadi.SX.sym(f"g{i}") for i in range(n_corners)]
    external_s = casadi.SX.sym("theta", 3)
    rate = centroidal_derivative(
        com_s, momentum_s, positions_s, forces_s, status_s, mass=12.5, external_force=external_s, ops=casadi_ops()
    )
    function = casadi.Function(
        "rate",
        [com_s, momentum_s, *positions_s, *forces_s, *status_s, external_s],
        [rate.com_velocity, rate.linear_momentum_rate, rate.angular_momentum_rate],
    )
    for _ in range(20):
        com, momentum = rng.normal(size=3), rng.normal(size=3)
        positions = [rng.normal(size=3) for _ in range(n_corners)]
        forces = [rng.normal(size=3) * 50 for _ in range(n_corners)]
        status = [float(s) for s in rng.integers(0, 2, size=n_corners)]
        external = rng.normal(size=3) * 10
        expected = centroidal_derivative(
            com, momentum, positions, forces, status, mass=12.5, external_force=external, ops=NUMPY_OPS
        )
        got = function(com, momentum, *positions, *forces, *status, external)
        for a, b in zip(got, expected):
            np.testing.assert_allclose(np.asarray(a).ravel(), b, rtol=1e-12, atol=1e-12)


def test_dynamics_physics():
    # One corner under the CoM carrying the weight: no acceleration, no torque.
    rate = centroidal_derivative(
        np.array([0.0, 0.0, 1.0]), np.zeros(3), [np.zeros(3)], [np.array([0, 0, 9.81 * 2])], [1], mass=2.0
    )
    np.testing.assert_allclose(rate.linear_momentum_rate, 0, atol=1e-12)
    np.testing.assert_allclose(rate.angular_momentum_rate, 0, atol=1e-12)
    # An inactive contact contributes nothing.
    rate = centroidal_derivative(np.zeros(3), np.zeros(3), [np.ones(3)], [np.ones(3)], [0], mass=1.0)
    np.testing.assert_allclose(rate.linear_momentum_rate, [0, 0, -9.81])


def test_friction_cone_matrix():
    cone = linearized_cone(0.5)
    assert np.all(cone @ np.array([0.1, -0.2, 1.0]) <= 0)
    assert cone_violation(np.array([0.6, 0, 1.0]), np.eye(3), 0.5) > 0
    assert cone_violation(np.array([0.0, 0, -1.0]), np.eye(3), 0.5) > 0


def test_simulator_matches_fine_integration():
    robot = FloatingMassRobot(mass=30.0, contacts=[{"name": "left_foot"}, {"name": "right_foot"}])
    context = BuildContext(robot=robot, scenario=ScenarioConfig(com_force=(5.0, -3.0, 0.0)), base_dt=0.01,
                           period_ticks=1, rng=np.random.default_rng(0))
    sim = CentroidalSimulator(CentroidalSimConfig(), context)
    plan = standing_plan(height=0.5)
    state = sim.reset(plan=plan)
    rng = np.random.default_rng(1)
    forces = {name: np.abs(rng.normal(size=(4, 3))) * [5, 5, 80] for name in ("left_foot", "right_foot")}
    command = WbcCommand(tick=0, corner_forces=forces, contacts_active={"left_foot": True, "right_foot": True})
    state = sim.step(command, tick=0, time=0.0)
    # Reference: the same held forces integrated with 10 000 tiny Euler steps.
    com = np.array([0.0, 0.0, 0.5])
    momentum, angular = np.zeros(3), np.zeros(3)
    positions = {name: plan.contact_plan.phases[name][0].position for name in forces}
    total_contact = sum(f.sum(axis=0) for f in forces.values())
    h = 0.01 / 10_000
    corners = robot.corners()
    points = {n: positions[n] + corners[n] for n in forces}  # flat feet, identity rotation
    for _ in range(10_000):
        torque = sum(np.cross(points[n] - com, forces[n]).sum(axis=0) for n in forces)
        acceleration = (total_contact + 30.0 * np.array([0, 0, -9.81]) + [5.0, -3.0, 0.0]) / 30.0
        angular = angular + h * torque
        com_next = com + h * momentum / 30.0 + 0.5 * h * h * acceleration
        momentum = momentum + h * 30.0 * acceleration
        com = com_next
    np.testing.assert_allclose(state.centroidal.com_position, com, atol=1e-9)
    np.testing.assert_allclose(state.centroidal.linear_momentum, momentum, atol=1e-9)
    np.testing.assert_allclose(state.centroidal.angular_momentum, angular, rtol=1e-4, atol=1e-7)
    assert state.tick == 1
