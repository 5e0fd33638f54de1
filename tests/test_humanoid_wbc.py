"""The whole-body QP on flat feet while walking: force ramps at contact
switches and the swinging sole's orientation."""

from __future__ import annotations

import numpy as np
import pytest

from layered_locomotion.messages import ContactPhase, ContactPlan, PlannerOutput
from layered_locomotion.planning.stand_planner import ConstantCom
from layered_locomotion.planning.swing import SwingTrajectory
from layered_locomotion.rotations import yaw_rotation
from layered_locomotion.testing.fakes import constant_mpc
from layered_locomotion.testing.stacks import moving_stand

pytestmark = pytest.mark.usefixtures("repo_cwd")

LIFT, TOUCHDOWN = 0.1, 0.3  # [s] of the right foot's step
RAMP = 0.05  # [s]


def stepping_plan(stand, *, lift: float = LIFT, touchdown: float = TOUCHDOWN) -> PlannerOutput:
    """The standing plan with the right foot stepping in place from ``lift`` to ``touchdown``."""
    plan = stand.plan
    phases = dict(plan.contact_plan.phases)
    (standing,) = phases["right_foot"]
    phases["right_foot"] = (
        ContactPhase(0.0, lift, standing.position, standing.rotation),
        ContactPhase(touchdown, np.inf, standing.position, standing.rotation),
    )
    position = np.asarray(stand.state.contact_positions["right_foot"])
    swing = SwingTrajectory(start_time=lift, end_time=touchdown, start=position, end=position, apex=0.03)
    return PlannerOutput(
        tick=0,
        contact_plan=ContactPlan(phases=phases, corners=plan.contact_plan.corners),
        com_trajectory=ConstantCom(stand.state.centroidal.com_position),
        swing_trajectories={"right_foot": swing},
    )


def right_foot_normal_forces(ramp_s: float) -> tuple[np.ndarray, float, float]:
    """The right sole's total normal force [N] at each WBC tick through its
    lift-off and touchdown, with an MPC that asks for the standing forces
    throughout; the WBC period [s] and the ramp's full force [N]."""
    stand = moving_stand("g1", contact_ramp_s=ramp_s)
    wbc, state = stand.wbc, stand.state
    plan = stepping_plan(stand)
    mpc = constant_mpc(state, wbc.robot.corners(), tick=0, force_per_corner=stand.force_per_corner)
    period = wbc.dt / wbc.base_dt
    forces = []
    for k in range(int(0.45 / wbc.dt)):
        tick = int(k * period)
        time = tick * wbc.base_dt
        command = wbc.step(state, plan, mpc, tick=tick, time=time)
        assert wbc.last_status == "PROXQP_SOLVED"
        for name, corners in wbc.last_forces.items():
            normals = corners[:, 2]
            assert normals.min() >= -1e-6  # no corner pulls: the CoP stays inside the sole
            if normals.sum() > 1.0:
                local = np.asarray(wbc.robot.corners()[name])
                cop = normals @ local[:, :2] / normals.sum()
                assert np.all(cop >= local[:, :2].min(axis=0) - 1e-9) and np.all(cop <= local[:, :2].max(axis=0) + 1e-9)
        right = wbc.last_forces.get("right_foot")
        forces.append(0.0 if right is None else float(right[:, 2].sum()))
        assert command.contacts_active["right_foot"] == plan.contact_plan.is_active("right_foot", time)
    return np.array(forces), wbc.dt, 9.81 * wbc.mass


@pytest.mark.parametrize("robot", ["g1"])
def test_contact_switches_without_force_jumps_above_the_ramp(robot):
    forces, dt, weight = right_foot_normal_forces(RAMP)
    largest_step = weight * dt / RAMP
    assert np.max(np.abs(np.diff(forces))) <= largest_step + 1e-3
    # it carries its half of the weight before and after the step (the ramp rises again after touchdown)
    assert forces[0] > 0.4 * weight and forces[int(0.4 / dt)] > 0.4 * weight
    assert forces[int(0.2 / dt)] == 0.0  # and nothing in the air
    # without the ramps the same plan makes the force jump at lift-off and touchdown
    unramped, _, _ = right_foot_normal_forces(0.0)
    assert np.max(np.abs(np.diff(unramped))) > 3 * largest_step


def test_swinging_sole_is_held_at_its_landing_orientation():
    stand = moving_stand("g1")
    wbc, state = stand.wbc, stand.state
    landing_yaw = 0.2
    plan = stepping_plan(stand)
    phases = dict(plan.contact_plan.phases)
    first, last = phases["right_foot"]
    phases["right_foot"] = (first, ContactPhase(last.start_time, last.end_time, last.position, yaw_rotation(landing_yaw)))
    plan = PlannerOutput(tick=0, contact_plan=ContactPlan(phases=phases, corners=plan.contact_plan.corners),
                         com_trajectory=plan.com_trajectory, swing_trajectories=plan.swing_trajectories)
    mpc = constant_mpc(state, wbc.robot.corners(), tick=0, force_per_corner=stand.force_per_corner)
    wbc.step(state, plan, mpc, tick=200, time=0.2)
    task = wbc.task("swing_foot")
    np.testing.assert_allclose(task.orientations["right_foot"], yaw_rotation(landing_yaw))
    terms = wbc.terms_builder.compute(*wbc.robot.mujoco_to_pinocchio(state.qpos, state.qvel))
    objective = task.objective(terms, wbc._last_layout)
    assert objective.a.shape[0] == 6  # 3 linear and 3 angular rows for the flat foot
    # the angular rows ask for a yaw acceleration towards the landing yaw
    index = terms.contact_index["right_foot"]
    angular_velocity = terms.contact_velocities[index, 3:]
    demanded = objective.b[3:] + terms.contact_drifts[index, 3:] + task.kd * angular_velocity
    assert demanded[2] > 0.0
    # the QP's solution turns the sole that way
    yaw_acceleration = (terms.contact_jacobians[index, 3:] @ wbc.last_accelerations + terms.contact_drifts[index, 3:])[2]
    assert yaw_acceleration > 0.0


def test_torso_frame_terms_match_finite_differences():
    import pinocchio as pin

    stand = moving_stand("g1", tasks={"torso_orientation": {"frame": "torso_link"}})
    wbc = stand.wbc
    builder, model = wbc.terms_builder, wbc.terms_builder.model
    rng = np.random.default_rng(1)
    q0, _ = wbc.robot.mujoco_to_pinocchio(stand.state.qpos, stand.state.qvel)
    q0 = pin.integrate(model, q0, rng.normal(scale=0.1, size=model.nv))
    v, a = rng.normal(scale=0.5, size=model.nv), rng.normal(scale=2.0, size=model.nv)
    step = 1e-6

    def torso(t):
        q = pin.integrate(model, q0, v * t + 0.5 * a * t * t)
        frame = builder.compute(q, v + a * t).oriented_frames["torso_link"]
        return frame.rotation.copy(), frame.velocity.copy()

    (r_minus, w_minus), (r_plus, w_plus) = torso(-step), torso(step)
    terms = builder.compute(q0, v).oriented_frames["torso_link"]
    np.testing.assert_allclose(pin.log3(r_plus @ r_minus.T) / (2 * step), terms.velocity, atol=1e-6)
    np.testing.assert_allclose((w_plus - w_minus) / (2 * step), terms.jacobian @ a + terms.drift, atol=1e-4)
    # the task asks the frame's angular acceleration towards its target: Kp log(R* Rᵀ) + Kd (ω* − ω)
    task = wbc.task("torso_orientation")
    full = builder.compute(q0, v)
    frame = full.oriented_frames["torso_link"]
    task.set_target(orientation=yaw_rotation(0.1) @ frame.rotation, angular_velocity=frame.velocity + [0.0, 0.2, 0.0])
    objective = task.objective(full, wbc._stance_qp(()).layout)
    np.testing.assert_allclose(objective.a, frame.jacobian)
    np.testing.assert_allclose(objective.b + frame.drift, [0.0, task.kd * 0.2, task.kp * 0.1], atol=1e-9)


def test_torso_task_on_a_missing_frame_is_a_config_error():
    from layered_locomotion.exceptions import ConfigError

    with pytest.raises(ConfigError, match="no frames"):
        moving_stand("g1", tasks={"torso_orientation": {"frame": "no_such_link"}})
