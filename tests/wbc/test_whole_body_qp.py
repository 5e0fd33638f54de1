"""Whole-body QP: constraints respected, closed loop stands, fallback counted."""

from __future__ import annotations

import contextlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from layered_locomotion.testing.models import robot_available
from layered_locomotion.testing.stacks import build_layer_from_dict as build_layer
from layered_locomotion.testing.stacks import standing_stack_dict as stack_dict

from layered_locomotion.centroidal.friction import cone_violation
from layered_locomotion.exceptions import ConfigError

from layered_locomotion.testing.fakes import constant_mpc

pytestmark = pytest.mark.usefixtures("repo_cwd")

REPO = Path(__file__).resolve().parents[2]


def _flat_foot_robot() -> str:
    """A humanoid with flat, four-corner feet (6 held rows per foot): ergoCub when
    its files are there (../shared, relative to the repository, as the tests
    run), else G1 from the pip packages — so CI covers these paths too."""
    with contextlib.chdir(REPO):
        return "ergocub" if robot_available("ergocub") else "g1"


FLAT_FOOT_ROBOT = _flat_foot_robot()


def layers(robot: str = "aliengo", **wbc_options):
    data = stack_dict(robot)
    sim = build_layer(data, "sim")
    planner = build_layer(data, "planner")
    wbc = build_layer(data, "wbc", **wbc_options)
    state = sim.reset()
    planner.reset(initial_state=state)
    wbc.reset(initial_state=state)
    return sim, planner, wbc, state


def weight_share(wbc) -> np.ndarray:
    corners = sum(len(c) for c in wbc.robot.corners().values())
    return np.array([0.0, 0.0, 9.81 * wbc.mass / corners])


@pytest.mark.parametrize("robot", ["aliengo", "g1"])
def test_forces_in_cones_and_torques_in_limits(robot):
    sim, planner, wbc, state = layers(robot, torque_limit_scale=0.5)
    plan = planner.step(state, tick=0, time=0.0)
    # Ask for tangential forces far outside the cone: the QP must not follow.
    wanted = weight_share(wbc) + np.array([3.0, -2.0, 0.0]) * weight_share(wbc)[2]
    mpc = constant_mpc(state, wbc.robot.corners(), tick=0, force_per_corner=wanted)
    command = wbc.step(state, plan, mpc, tick=0, time=0.0)
    assert wbc.last_status == "PROXQP_SOLVED" and wbc.fallback_count == 0
    for name, forces in wbc.last_forces.items():
        rotation = plan.contact_plan.active_phase(name, 0.0).rotation
        for force in forces:
            assert cone_violation(force, rotation, wbc.mu) <= 1e-6
            assert force @ rotation[:, 2] <= wbc.config.max_normal_force + 1e-6
    assert np.all(np.abs(command.joint_torques) <= 0.5 * wbc.robot.torque_limits + 1e-6)
    assert command.joint_positions.shape == command.joint_velocities.shape == (wbc.nv - 6,)


def test_standing_closed_loop_follows_mpc_normal_forces():
    sim, planner, wbc, state = layers("aliengo")
    plan = planner.step(state, tick=0, time=0.0)
    start = state.qpos[2]
    for tick in range(600):
        if tick % 5 == 0:
            mpc = constant_mpc(state, wbc.robot.corners(), tick=tick, force_per_corner=weight_share(wbc))
            command = wbc.step(state, plan, mpc, tick=tick, time=tick * 1e-3)
        state = sim.step(command, tick=tick, time=tick * 1e-3)
    assert not state.fallen and wbc.fallback_count == 0
    assert abs(state.qpos[2] - start) < 0.01
    measured = sim.contact_forces()
    for name, force in measured.items():
        assert abs(force[2] - weight_share(wbc)[2]) < 0.1 * 9.81 * wbc.mass


def test_infeasible_qp_falls_back_and_is_counted():
    # No torque and no contact force can hold the pinned feet against gravity.
    sim, planner, wbc, state = layers("aliengo", torque_limit_scale=1e-4, max_normal_force=1e-3)
    plan = planner.step(state, tick=0, time=0.0)
    mpc = constant_mpc(state, wbc.robot.corners(), tick=0, force_per_corner=weight_share(wbc))
    command = wbc.step(state, plan, mpc, tick=0, time=0.0)
    assert wbc.fallback_count == 1 and wbc.last_status != "PROXQP_SOLVED"
    # Documented fallback: gravity torques (no previous solution), PD to the nominal posture.
    assert np.array_equal(command.joint_positions, sim.robot.nominal_configuration()[7:])
    assert np.all(command.joint_velocities == 0.0)
    wbc.step(state, plan, mpc, tick=5, time=0.005)
    assert wbc.fallback_count == 2


def test_fallbacks_reach_the_run_result():
    from layered_locomotion.config.stack import config_from_dict
    from layered_locomotion.scheduler.loop import build_stack

    data = stack_dict("aliengo")
    data["schedule"]["duration_s"] = 0.03
    data["wbc"] = {"kind": "whole_body_qp", "torque_limit_scale": 1e-4, "max_normal_force": 1e-3}
    result = build_stack(config_from_dict(data)).run()
    assert result.fallbacks["wbc"] == result.call_counts["wbc"] > 0


def test_needs_a_model_robot():
    data = stack_dict()
    data["robot"] = {"kind": "floating_mass"}
    with pytest.raises(ConfigError, match="robot kind 'model'"):
        build_layer(data, "wbc")


def test_bad_force_bounds_rejected():
    from layered_locomotion.config.stack import config_from_dict

    data = stack_dict()
    data["wbc"] = {"kind": "whole_body_qp", "min_normal_force": 10.0, "max_normal_force": 1.0}
    with pytest.raises(ConfigError, match="min_normal_force"):
        config_from_dict(data)


def test_configs_stay_light():
    code = (
        "import sys; from layered_locomotion.config import load_config;"
        "c = load_config('configs/ergocub_stand.yaml'); c.robot.name;"
        "print(sorted(m for m in ('mujoco', 'pinocchio', 'proxsuite', 'casadi') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_model_robot_exposes_mass_friction_corners():
    from layered_locomotion.config.robot import ModelRobot, robot_corners

    robot = ModelRobot(name="aliengo")
    assert robot.mass == pytest.approx(24.638, abs=1e-3)
    assert robot.friction == 0.6
    assert set(robot_corners(robot)) == {"FL", "FR", "RL", "RR"}
    assert robot.robot_model() is ModelRobot(name="aliengo").robot_model()  # cached


# ---------------------------------------------------------------- fast assembly


def _rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    import pinocchio as pin

    return pin.exp3(np.asarray(axis, float) / np.linalg.norm(axis) * angle)


def _stepped(robot: str, **wbc_options):
    """A controller after one step, and the terms of its state."""
    sim, planner, wbc, state = layers(robot, **wbc_options)
    plan = planner.step(state, tick=0, time=0.0)
    mpc = constant_mpc(state, wbc.robot.corners(), tick=0, force_per_corner=weight_share(wbc))
    wbc.step(state, plan, mpc, tick=0, time=0.0)
    q, v = wbc.robot.mujoco_to_pinocchio(state.qpos, state.qvel)
    v = v + np.random.default_rng(0).normal(scale=0.2, size=v.size)  # nonzero drifts and velocities
    return wbc, plan, wbc.terms_builder.compute(q, v)


@pytest.mark.parametrize("robot", ["aliengo", FLAT_FOOT_ROBOT])
def test_fast_cost_assembly_equals_the_sum_of_tasks(robot):
    from layered_locomotion.messages import ContactPhase, SwingSample
    from layered_locomotion.wbc.qp_tasks import Task

    wbc, plan, terms = _stepped(robot, tasks={"contact_force": {"tangential_weight": 2e-3}})
    stance = tuple(wbc.robot.contact_names[:-1])  # one foot swinging
    qp = wbc._stance_qp(stance)
    # Tilted planned contact frames (rebuilds the fixed parts), a swing target.
    phases = tuple(
        ContactPhase(0.0, 1.0, np.zeros(3), _rotation_about([1.0, 0.5 * i, 0.2], 0.1 + 0.05 * i))
        for i in range(len(stance))
    )
    assert qp.set_contact_frames(phases)
    rng = np.random.default_rng(1)
    force_task = wbc.task("contact_force")
    force_task.set_target(forces=rng.normal(scale=50.0, size=(len(qp.corner_rotations), 3)), rotations=qp.corner_rotations)
    wbc.task("swing_foot").set_target(targets={wbc.robot.contact_names[-1]: SwingSample(*rng.normal(size=(3, 3)))})
    qp.rebuild_fixed_hessian(wbc.fixed_tasks)
    wbc._fill_cost(terms, qp)
    hessian, gradient = np.zeros_like(qp.problem.hessian), np.zeros_like(qp.problem.gradient)
    for task in wbc.tasks:
        Task.add_to(task, hessian, gradient, terms, qp.layout)  # the definition: w AᵀA, −w Aᵀb
    scale = np.abs(hessian).max()
    assert np.allclose(qp.problem.hessian, hessian, rtol=0.0, atol=1e-12 * scale)
    assert np.allclose(qp.problem.gradient, gradient, rtol=0.0, atol=1e-12 * np.abs(gradient).max())
    # The friction rows follow the tilted frames: pyramid facets and normal of each corner.
    from layered_locomotion.centroidal.friction import linearized_cone

    nv = wbc.nv
    for k, rotation in enumerate(force_task.rotations):
        block = qp.problem.in_matrix[5 * k : 5 * k + 5, nv + 3 * k : nv + 3 * k + 3]
        assert np.allclose(block[:4], linearized_cone(wbc.mu)[:4] @ rotation.T)
        assert np.allclose(block[4], rotation[:, 2])


@pytest.mark.parametrize("robot", ["aliengo", FLAT_FOOT_ROBOT])
def test_solution_satisfies_the_dynamics_and_holds_the_contacts(robot):
    sim, planner, wbc, state = layers(robot)
    plan = planner.step(state, tick=0, time=0.0)
    mpc = constant_mpc(state, wbc.robot.corners(), tick=0, force_per_corner=weight_share(wbc))
    command = wbc.step(state, plan, mpc, tick=0, time=0.0)
    q, v = wbc.robot.mujoco_to_pinocchio(state.qpos, state.qvel)
    terms = wbc.terms_builder.compute(q, v)
    generalized = terms.mass_matrix @ wbc.last_accelerations + terms.bias
    for name, forces in wbc.last_forces.items():
        generalized -= terms.contact(name).corner_jacobians.reshape(-1, wbc.nv).T @ forces.ravel()
    assert np.allclose(generalized[:6], 0.0, atol=1e-5)  # unactuated base
    assert np.allclose(generalized[6:], command.joint_torques, atol=1e-9)
    for name in wbc.last_forces:
        contact = terms.contact(name)
        rows = 3 if len(wbc.robot.corners()[name]) == 1 else 6
        acceleration = contact.jacobian[:rows] @ wbc.last_accelerations + contact.drift[:rows]
        wanted = -wbc.config.held_contacts.kd * contact.velocity[:rows]
        assert np.allclose(acceleration, wanted, atol=1e-5)


@pytest.mark.parametrize("robot", ["aliengo", FLAT_FOOT_ROBOT])
def test_robot_terms_match_pinocchio_references(robot):
    import pinocchio as pin

    wbc, _, terms = _stepped(robot)
    model = wbc.terms_builder.model
    data = model.createData()
    q, v = terms.q, terms.v
    pin.computeAllTerms(model, data, q, v)
    assert np.allclose(terms.mass_matrix, np.triu(data.M) + np.triu(data.M, 1).T, atol=1e-10)
    assert np.allclose(terms.centroidal_map @ v, terms.momentum, atol=1e-10)
    assert np.allclose(terms.base_angular_jacobian, pin.getJointJacobian(model, data, 1, pin.LOCAL_WORLD_ALIGNED)[3:])
    pin.updateFramePlacements(model, data)
    for name, frame, corners in zip(wbc.robot.contact_names, wbc.robot.contact_frame_ids, wbc.robot.contact_corners):
        jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        rotation = data.oMf[frame].rotation
        for corner, corner_jacobian in zip(corners, terms.contact(name).corner_jacobians):
            # A point r = R p off the frame origin moves with J_lin + ω × r.
            offset = rotation @ corner
            expected = jacobian[:3] + np.cross(jacobian[3:].T, offset).T
            assert np.allclose(corner_jacobian, expected, atol=1e-12)
    assert np.array_equal(wbc.terms_builder.gravity_torque(q), pin.computeGeneralizedGravity(model, model.createData(), q))


@pytest.mark.parametrize("airborne", [1, "all"])
def test_fewer_stance_contacts_and_flight_solve(airborne):
    from dataclasses import replace

    from layered_locomotion.messages import ContactPhase, ContactPlan

    sim, planner, wbc, state = layers("g1")  # flat feet with corners, from pip packages
    plan = planner.step(state, tick=0, time=0.0)
    names = wbc.robot.contact_names if airborne == "all" else wbc.robot.contact_names[:airborne]
    # The same plan with the airborne feet's phases starting later: they are not in stance at t = 0.
    phases = {
        name: tuple(ContactPhase(1.0, 2.0, p.position, p.rotation) for p in stages) if name in names else stages
        for name, stages in plan.contact_plan.phases.items()
    }
    airborne_plan = replace(plan, contact_plan=ContactPlan(phases=phases, corners=plan.contact_plan.corners))
    mpc = constant_mpc(state, wbc.robot.corners(), tick=0, force_per_corner=weight_share(wbc))
    command = wbc.step(state, airborne_plan, mpc, tick=0, time=0.0)
    assert wbc.last_status == "PROXQP_SOLVED" and wbc.fallback_count == 0
    assert set(wbc.last_forces) == set(wbc.robot.contact_names) - set(names)
    assert not any(command.contacts_active[n] for n in names)
    assert np.all(np.isfinite(command.joint_torques))


def test_force_targets_follow_the_mpc_corner_sets():
    """The MPC's corner forces of the stance corners, and its total: picked as
    rows of the stacked forces when the MPC has the robot's corners, shared
    equally (or zero when missing) when it has others — also when the same
    stance QP saw the robot's corners before (the memo is per corner set)."""
    from layered_locomotion.messages import MpcSolution, SolverStats

    _, _, wbc, _ = layers(FLAT_FOOT_ROBOT)
    corners = wbc.robot.corners()
    names = list(corners)
    qp = wbc._stance_qp(tuple(names))
    rng = np.random.default_rng(2)

    def mpc_with(forces):
        return MpcSolution(
            tick=0, knot_dt=0.05, corner_forces=forces, contact_positions={}, footholds={},
            com_position=np.zeros((3, 3)), com_velocity=np.zeros((3, 3)), angular_momentum=np.zeros((3, 3)),
            stats=SolverStats(True, "fake", 0, 0.0),
        )

    # The robot's corners, in another order than the stance: rows in stance order.
    robot_forces = {n: rng.normal(size=(2, len(corners[n]), 3)) for n in reversed(names)}
    targets, total = wbc._force_targets(mpc_with(robot_forces), 1, qp)
    np.testing.assert_array_equal(targets, np.concatenate([robot_forces[n][1] for n in names]))
    np.testing.assert_allclose(total, sum(f[1].sum(axis=0) for f in robot_forces.values()), atol=1e-12)
    # One point per contact, one contact missing: totals shared equally, the missing one zero.
    point_forces = {n: rng.normal(size=(2, 1, 3)) for n in names[1:]}
    targets, total = wbc._force_targets(mpc_with(point_forces), 0, qp)
    expected = [np.zeros((len(corners[names[0]]), 3))]
    expected += [np.tile(point_forces[n][0, 0] / len(corners[n]), (len(corners[n]), 1)) for n in names[1:]]
    np.testing.assert_allclose(targets, np.concatenate(expected), atol=1e-12)
    np.testing.assert_allclose(total, sum(f[0, 0] for f in point_forces.values()), atol=1e-12)
    # No forces at all: zero targets and total.
    targets, total = wbc._force_targets(mpc_with({}), 0, qp)
    assert targets.shape == (sum(len(c) for c in corners.values()), 3) and not targets.any() and not total.any()


def test_last_forces_are_the_last_solutions_corner_forces():
    _, planner, wbc, state = layers()
    assert wbc.last_forces == {}
    plan = planner.step(state, tick=0, time=0.0)
    mpc = constant_mpc(state, wbc.robot.corners(), tick=0, force_per_corner=weight_share(wbc))
    wbc.step(state, plan, mpc, tick=0, time=0.0)
    forces = wbc.last_forces
    assert set(forces) == set(wbc.robot.contact_names)
    total = sum(f.sum(axis=0) for f in forces.values())
    assert total[2] == pytest.approx(9.81 * wbc.mass, rel=0.05)  # standing still: the weight
    wbc.reset(initial_state=state)
    assert wbc.last_forces == {}
