"""Whole-body QP tasks: their Jacobians and drifts against finite differences,
their targets against known values, and the configurable task list."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from layered_locomotion.exceptions import ConfigError
from layered_locomotion.messages import SwingSample
from layered_locomotion.testing.fakes import constant_mpc
from layered_locomotion.testing.stacks import build_layer_from_dict as build_layer
from layered_locomotion.testing.stacks import standing_stack_dict as stack_dict
from layered_locomotion.testing.stacks import moving_stand
from layered_locomotion.wbc.qp_tasks import (
    BaseOrientationTask,
    ContactForceTask,
    MomentumTask,
    PostureTask,
    SwingFootTask,
    VariableLayout,
)

pytestmark = pytest.mark.usefixtures("repo_cwd")

STEP = 1e-6  # [s] of the central differences


@pytest.fixture(scope="module")
def aliengo_wbc():
    data = stack_dict("aliengo")
    sim, wbc = build_layer(data, "sim"), build_layer(data, "wbc")
    state = sim.reset()
    wbc.reset(initial_state=state)
    return wbc, state


def _moving_state(wbc, state, seed: int = 0):
    """A state off the nominal one with nonzero velocities, and a random ``v̇``."""
    rng = np.random.default_rng(seed)
    q, v = wbc.robot.mujoco_to_pinocchio(state.qpos, state.qvel)
    model = wbc.terms_builder.model
    q = pin.integrate(model, q, rng.normal(scale=0.1, size=model.nv))
    v = rng.normal(scale=0.5, size=model.nv)
    return q, v, rng.normal(scale=2.0, size=model.nv)


def _rate(quantity, wbc, q, v, acceleration):
    """``d/dt quantity(q(t), v(t))`` at t = 0 along ``q̇ = v``, ``v̇ = acceleration`` (central difference)."""
    model = wbc.terms_builder.model

    def at(t):
        return quantity(pin.integrate(model, q, v * t + 0.5 * acceleration * t * t), v + acceleration * t)

    return (at(STEP) - at(-STEP)) / (2 * STEP)


def _layout(wbc):
    return VariableLayout(nv=wbc.nv, stance=(), corner_counts=())


def test_momentum_task_rows_are_the_momentum_rate(aliengo_wbc):
    wbc, state = aliengo_wbc
    q, v, acceleration = _moving_state(wbc, state)
    task = MomentumTask(mass=wbc.mass, linear_weight=4.0, angular_weight=0.25, kp=50.0, kd=14.0, angular_kd=10.0)
    task.set_target(com_position=np.zeros(3), com_velocity=np.zeros(3), angular_momentum=np.zeros(3), total_force=np.zeros(3))
    terms = wbc.terms_builder.compute(q, v)
    objective = task.objective(terms, _layout(wbc))
    axes = np.array([2.0] * 3 + [0.5] * 3)  # √ of the weights
    # A v̇ − b = axes (ḣ(v̇) − ḣ*): recover ḣ(v̇) and compare with the momentum's derivative.
    predicted = (objective.a @ acceleration - objective.b) / axes + task.desired_rate(terms)
    data = wbc.terms_builder.model.createData()

    def momentum(q_, v_):
        return pin.computeCentroidalMomentum(wbc.terms_builder.model, data, q_, v_).vector.copy()

    expected = _rate(momentum, wbc, q, v, acceleration)
    np.testing.assert_allclose(predicted, expected, rtol=1e-5, atol=1e-4)


def test_momentum_task_target_is_the_mpc_force_plus_pd(aliengo_wbc):
    wbc, state = aliengo_wbc
    q, v, _ = _moving_state(wbc, state)
    terms = wbc.terms_builder.compute(q, v)
    task = MomentumTask(mass=wbc.mass, linear_weight=1.0, angular_weight=1.0, kp=50.0, kd=14.0, angular_kd=10.0)
    force = np.array([3.0, -2.0, wbc.mass * 9.81 + 5.0])
    offset, angular = np.array([0.01, 0.0, -0.02]), np.array([0.0, 0.3, 0.0])
    task.set_target(
        com_position=terms.com + offset,
        com_velocity=terms.momentum[:3] / wbc.mass,
        angular_momentum=terms.momentum[3:] + angular,
        total_force=force,
    )
    expected_linear = force + wbc.mass * np.array([0.0, 0.0, -9.81]) + wbc.mass * 50.0 * offset
    np.testing.assert_allclose(task.desired_rate(terms), np.concatenate([expected_linear, 10.0 * angular]), atol=1e-9)


def test_base_orientation_task_rows_are_the_base_angular_acceleration(aliengo_wbc):
    wbc, state = aliengo_wbc
    q, v, acceleration = _moving_state(wbc, state, seed=1)
    terms = wbc.terms_builder.compute(q, v)
    task = BaseOrientationTask(weight=1.0, kp=100.0, kd=20.0)
    # Target = the current orientation and angular velocity: the PD asks for 0, so A v̇ − b = ω̇(v̇).
    task.set_target(orientation=terms.base_rotation.copy(), angular_velocity=terms.base_angular_velocity.copy())
    objective = task.objective(terms, _layout(wbc))
    residual = objective.a @ acceleration - objective.b
    model, data = wbc.terms_builder.model, wbc.terms_builder.model.createData()

    def world_angular_velocity(q_, v_):
        pin.forwardKinematics(model, data, q_, v_)
        return data.oMi[1].rotation @ data.v[1].angular  # the free flyer's

    np.testing.assert_allclose(residual, _rate(world_angular_velocity, wbc, q, v, acceleration), rtol=1e-5, atol=1e-5)


def test_base_orientation_task_target_is_a_pd_on_the_rotation_error(aliengo_wbc):
    wbc, state = aliengo_wbc
    q, v, _ = _moving_state(wbc, state, seed=2)
    terms = wbc.terms_builder.compute(q, v)
    task = BaseOrientationTask(weight=1.0, kp=100.0, kd=20.0)
    turn = pin.exp3(np.array([0.0, 0.0, 0.1]))
    task.set_target(orientation=turn @ terms.base_rotation, angular_velocity=terms.base_angular_velocity + [0.0, 0.2, 0.0])
    objective = task.objective(terms, _layout(wbc))
    np.testing.assert_allclose(objective.b + terms.base_angular_drift, [0.0, 20.0 * 0.2, 100.0 * 0.1], atol=1e-9)
    assert objective.name == "base_orientation" and objective.weight == 1.0


def test_swing_task_rows_are_the_foot_acceleration(aliengo_wbc):
    wbc, state = aliengo_wbc
    q, v, acceleration = _moving_state(wbc, state, seed=3)
    terms = wbc.terms_builder.compute(q, v)
    name = wbc.robot.contact_names[0]
    foot = terms.contact(name)
    task = SwingFootTask(weight=10.0, kp=400.0, kd=40.0)
    # Target = where the foot is, as fast, no feed-forward: A v̇ − b = the foot's acceleration.
    task.set_target(targets={name: SwingSample(foot.position.copy(), foot.velocity[:3].copy(), np.zeros(3))})
    objective = task.objective(terms, _layout(wbc))
    residual = objective.a @ acceleration - objective.b
    frame = wbc.robot.contact_frame_ids[0]
    model, data = wbc.terms_builder.model, wbc.terms_builder.model.createData()

    def foot_velocity(q_, v_):
        pin.forwardKinematics(model, data, q_, v_)
        pin.updateFramePlacements(model, data)
        return pin.getFrameVelocity(model, data, frame, pin.LOCAL_WORLD_ALIGNED).linear.copy()

    np.testing.assert_allclose(residual, _rate(foot_velocity, wbc, q, v, acceleration), rtol=1e-5, atol=1e-5)


def test_swing_task_target_is_a_pd_on_the_trajectory(aliengo_wbc):
    wbc, state = aliengo_wbc
    q, v, _ = _moving_state(wbc, state, seed=3)
    terms = wbc.terms_builder.compute(q, v)
    name = wbc.robot.contact_names[0]
    foot = terms.contact(name)
    task = SwingFootTask(weight=10.0, kp=400.0, kd=40.0)
    shift, slower, feedforward = np.array([0.01, -0.02, 0.03]), np.array([0.0, 0.1, 0.0]), np.array([0.5, 0.0, -1.0])
    task.set_target(targets={name: SwingSample(foot.position + shift, foot.velocity[:3] + slower, feedforward)})
    objective = task.objective(terms, _layout(wbc))
    np.testing.assert_allclose(objective.b + foot.drift[:3], feedforward + 400.0 * shift + 40.0 * slower, atol=1e-9)


def test_posture_task_target_is_a_pd_to_the_nominal_posture(aliengo_wbc):
    wbc, state = aliengo_wbc
    q, v, _ = _moving_state(wbc, state, seed=4)
    terms = wbc.terms_builder.compute(q, v)
    nominal = q[7:] + 0.1
    task = PostureTask(weight=0.5, kp=50.0, kd=14.0, nominal=nominal)
    objective = task.objective(terms, _layout(wbc))
    np.testing.assert_allclose(objective.b, 50.0 * 0.1 - 14.0 * v[6:], atol=1e-12)
    assert objective.columns == slice(6, wbc.nv) and objective.weight == 0.5


def test_contact_force_task_weighs_normal_and_tangential_components():
    task = ContactForceTask(normal_weight=4.0, tangential_weight=0.0, tangential_regularization=1.0)
    tilt = pin.exp3(np.array([0.3, 0.0, 0.0]))
    target = np.array([[5.0, 0.0, 100.0]])
    task.set_target(forces=target, rotations=tilt[None])
    layout = VariableLayout(nv=0, stance=("foot",), corner_counts=(1,))
    objective = task.objective(None, layout)
    force = tilt @ np.array([1.0, 2.0, 90.0])  # 1, 2 N along the tangents, 90 N along the normal
    cost = objective.weight * np.sum((objective.a @ force - objective.b) ** 2)
    # 4 (normal error)² + 1 (tangential force)²; the target's tangential part is not followed.
    normal_target = (tilt.T @ target[0])[2]
    assert cost == pytest.approx(4.0 * (90.0 - normal_target) ** 2 + 1.0 * (1.0**2 + 2.0**2))


# ---------------------------------------------------------------- the task list


def _solve(**wbc_options):
    wbc, state, plan, share = moving_stand("aliengo", **wbc_options)  # moving: every task has something to do
    mpc = constant_mpc(state, wbc.robot.corners(), tick=0, force_per_corner=share)
    command = wbc.step(state, plan, mpc, tick=0, time=0.0)
    assert wbc.fallback_count == 0
    return wbc, command


def test_default_task_list():
    wbc, _ = _solve()
    assert [t.name for t in wbc.tasks] == [
        "contact_force", "momentum", "base_orientation", "swing_foot", "posture", "regularization"
    ]


@pytest.mark.parametrize("dropped", ["posture", "momentum", "base_orientation"])
def test_dropping_a_task_changes_the_solution(dropped):
    full, full_command = _solve()
    fewer, fewer_command = _solve(tasks={dropped: None})
    assert dropped not in [t.name for t in fewer.tasks] and len(fewer.tasks) == len(full.tasks) - 1
    with pytest.raises(KeyError, match=dropped):
        fewer.task(dropped)
    assert np.abs(fewer.last_accelerations - full.last_accelerations).max() > 1e-3
    assert np.abs(fewer_command.joint_torques - full_command.joint_torques).max() > 1e-3


def test_task_weights_and_gains_come_from_the_config():
    wbc, _ = _solve(tasks={"posture": {"weight": 0.25, "kp": 7.0}, "swing_foot": {"kd": 3.0}})
    posture, swing = wbc.task("posture"), wbc.task("swing_foot")
    assert (posture.weight, posture.kp, posture.kd) == (0.25, 7.0, 14.0)  # kd keeps its default
    assert (swing.weight, swing.kp, swing.kd) == (10.0, 400.0, 3.0)


def test_regularization_cannot_be_dropped_and_old_keys_are_named():
    from layered_locomotion.config.stack import config_from_dict

    data = stack_dict("aliengo")
    data["wbc"] = {"kind": "whole_body_qp", "tasks": {"regularization": None}}
    with pytest.raises(ConfigError, match="regularization"):
        config_from_dict(data)
    data["wbc"] = {"kind": "whole_body_qp", "weights": {"posture": 0.001}}
    with pytest.raises(ConfigError, match=r"tasks\.posture\.weight"):
        config_from_dict(data)


def test_swing_task_stacks_the_feet_in_target_order(aliengo_wbc):
    """Several swinging feet: the rows of each foot, in the targets' order, as
    one foot's task gives them."""
    wbc, state = aliengo_wbc
    q, v, _ = _moving_state(wbc, state, seed=4)
    terms = wbc.terms_builder.compute(q, v)
    rng = np.random.default_rng(5)
    names = [wbc.robot.contact_names[2], wbc.robot.contact_names[0]]
    targets = {name: SwingSample(*rng.normal(size=(3, 3))) for name in names}
    task = SwingFootTask(weight=10.0, kp=400.0, kd=40.0)
    task.set_target(targets=targets)
    both = task.objective(terms, _layout(wbc))
    for k, name in enumerate(names):
        task.set_target(targets={name: targets[name]})
        one = task.objective(terms, _layout(wbc))
        np.testing.assert_array_equal(both.a[3 * k : 3 * k + 3], one.a)
        np.testing.assert_array_equal(both.b[3 * k : 3 * k + 3], one.b)
        foot = terms.contact(name)
        expected = targets[name].acceleration + 400.0 * (targets[name].position - foot.position)
        expected = expected + 40.0 * (targets[name].velocity - foot.velocity[:3]) - foot.drift[:3]
        np.testing.assert_allclose(one.b, expected, atol=1e-9)
