"""The placo_walk planner: the walk planner's footsteps with the CoM of placo's
walk pattern generator."""

from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.spatial import ConvexHull

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import FloatingMassRobot
from layered_locomotion.config.scenario import ScenarioConfig
from layered_locomotion.messages import CentroidalState, RobotState
from layered_locomotion.planning.placo_walk_config import PlacoWalkPlannerConfig
from layered_locomotion.planning.walk_planner_config import WalkPlannerConfig
from layered_locomotion.testing.models import robot_available
from layered_locomotion.testing.stacks import run_short_walk

FEET = {"left_foot": np.array([0.0, 0.12, 0.0]), "right_foot": np.array([0.0, -0.12, 0.0])}
SOLE = np.array([[0.1, 0.05, 0.0], [0.1, -0.05, 0.0], [-0.1, -0.05, 0.0], [-0.1, 0.05, 0.0]])  # FloatingMassRobot's


def standing_state() -> RobotState:
    qpos = np.zeros(7)
    qpos[3] = 1.0
    return RobotState(
        tick=0, time=0.0, mass=30.0,
        centroidal=CentroidalState(np.array([0.02, 0.0, 0.7]), np.zeros(3), np.zeros(3)),
        contact_positions=dict(FEET), contact_rotations={n: np.eye(3) for n in FEET},
        contacts_active={n: True for n in FEET}, qpos=qpos, qvel=np.zeros(6),
    )


def build(config):
    context = BuildContext(robot=FloatingMassRobot(mass=30.0), scenario=ScenarioConfig(), base_dt=0.001,
                           period_ticks=20, rng=np.random.default_rng(0))
    planner = config.build(context)
    planner.reset(initial_state=standing_state())
    return planner


OPTIONS = {"forward_speed": 0.2, "swing_duration": 0.5, "double_support_s": 0.2, "steps": 5, "zmp_inset": 0.02}


def test_the_config_is_light_and_refuses_what_placo_cannot_do():
    code = ("import sys, layered_locomotion.planning.placo_walk_config as c; c.PlacoWalkPlannerConfig(); "
            "assert 'placo' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
    with pytest.raises(ValidationError, match="step_adjustment is not available"):
        PlacoWalkPlannerConfig(step_adjustment=True)
    with pytest.raises(ValidationError, match=r"double_support_s = 0.22 s is 4.400 knots of knot_dt = 0.05 s"):
        PlacoWalkPlannerConfig(double_support_s=0.22)
    with pytest.raises(ValidationError, match=r"double_support_s = 0.05 s is under 2 knots"):
        PlacoWalkPlannerConfig(double_support_s=0.05)
    with pytest.raises(ValidationError, match="max_step_length"):  # the walk's own checks hold
        PlacoWalkPlannerConfig(forward_speed=1.0)


def test_placo_plans_over_the_walk_planners_footsteps_and_timings():
    placo_planner = build(PlacoWalkPlannerConfig(**OPTIONS))
    walk_planner = build(WalkPlannerConfig(**OPTIONS))
    for a, b in zip(placo_planner.pattern.steps, walk_planner.pattern.steps, strict=True):
        assert (a.contact, a.lift_time, a.touchdown_time, a.yaw) == (b.contact, b.lift_time, b.touchdown_time, b.yaw)
        np.testing.assert_array_equal(a.end, b.end)
    plan, steps = placo_planner.placo_plan, placo_planner.pattern.steps
    # placo's supports switch when the walk's feet do, its single supports a knot (0.05 s) before lift-off
    for step in steps:
        assert plan.support_is_both(step.lift_time - 0.075) and not plan.support_is_both(step.lift_time - 0.025)
        assert not plan.support_is_both(0.5 * (step.lift_time + step.touchdown_time))
        assert not plan.support_is_both(step.touchdown_time - 0.01) and plan.support_is_both(step.touchdown_time + 0.01)
    assert plan.t_start == pytest.approx(1.0) and plan.t_end == pytest.approx(steps[-1].touchdown_time + 0.55)
    # the numbers held are placo's trajectory
    com = placo_planner.com_trajectory
    times = np.random.default_rng(0).uniform(plan.t_start, plan.t_end, 200)
    position, velocity, acceleration = com.horizontal(times)
    np.testing.assert_allclose(position, [plan.get_p_world_CoM(t)[:2] for t in times], atol=1e-9)
    np.testing.assert_allclose(velocity, [plan.get_v_world_CoM(t)[:2] for t in times], atol=1e-8)
    np.testing.assert_allclose(acceleration, [plan.get_a_world_CoM(t)[:2] for t in times], atol=1e-7)
    copy = pickle.loads(pickle.dumps(com))  # a plan can go to an MPC worker
    np.testing.assert_array_equal(copy.sample(times).com_position, com.sample(times).com_position)


def test_the_placo_com_reference_is_continuous_and_its_zmp_stays_in_the_support_polygon():
    planner = build(PlacoWalkPlannerConfig(**OPTIONS, yaw_rate=0.2))
    com, plan, steps = planner.com_trajectory, planner.contact_plan, planner.pattern.steps
    times = np.linspace(0.0, steps[-1].touchdown_time + 1.5, 40001)
    dt = times[1] - times[0]
    reference = com.sample(times)
    position, velocity, acceleration = reference.com_position, reference.com_velocity, reference.com_acceleration
    np.testing.assert_allclose(np.gradient(position, dt, axis=0)[2:-2], velocity[2:-2], atol=1e-5)
    # piecewise constant jerk: at a knot where it steps by Δj the central difference is off by up to |Δj| dt / 4
    jerk = np.diff(acceleration, axis=0) / dt
    jerk_step = float(np.max(np.abs(np.diff(jerk, axis=0))))
    assert jerk_step < 50.0
    np.testing.assert_allclose(np.gradient(velocity, dt, axis=0)[2:-2], acceleration[2:-2], atol=jerk_step * dt / 4 + 1e-6)
    assert np.max(np.abs(np.diff(position, axis=0))) < 1e-3
    assert np.max(np.abs(np.diff(velocity, axis=0))) < 1e-3
    assert np.max(np.abs(np.diff(acceleration, axis=0))) < 0.02  # no acceleration step: jerk bounded
    np.testing.assert_allclose(position[:, 2], 0.7)
    np.testing.assert_allclose(position[0], [0.02, 0.0, 0.7], atol=1e-12)
    assert np.all(velocity[0] == 0.0)
    # it ends at rest between the final feet
    final = {s.contact: s.end for s in steps}
    np.testing.assert_allclose(position[-1, :2], 0.5 * (final["left_foot"] + final["right_foot"])[:2], atol=1e-3)
    np.testing.assert_allclose(velocity[-1], 0.0, atol=1e-9)
    # the ZMP x − ẍ/ω² inside the soles that stand (their convex hull in double support)
    omega2 = 9.81 / 0.7
    zmp = position[:, :2] - acceleration[:, :2] / omega2
    np.testing.assert_allclose(zmp, com.zmp(times), atol=1e-12)
    worst = -np.inf
    for time, point in zip(times[::20], zmp[::20]):
        corners = []
        for name in FEET:
            if plan.is_active(name, time):
                phase = plan.active_phase(name, time)
                corners.extend(phase.position[:2] + (phase.rotation @ SOLE.T).T[:, :2])
        hull = ConvexHull(np.array(corners))
        worst = max(worst, float(np.max(hull.equations @ np.array([*point, 1.0]))))
    assert worst < 0.0, f"ZMP {worst * 1e3:.1f} mm outside the support polygon"
    # it sways onto the stance foot in single support
    first = steps[0]  # the right foot swings
    middle = 0.5 * (first.lift_time + first.touchdown_time)
    assert com.zmp([middle])[0, 1] > 0.05


def test_placo_plan_failure_is_a_solver_error():
    from layered_locomotion.exceptions import SolverError

    # a 1 cm sole with a 2 cm margin leaves the ZMP nowhere to go
    class TinySoles(FloatingMassRobot):
        def corners(self):
            sole = 0.005 * np.sign(SOLE)
            return {n: sole for n in FEET}

    context = BuildContext(robot=TinySoles(mass=30.0), scenario=ScenarioConfig(), base_dt=0.001,
                           period_ticks=20, rng=np.random.default_rng(0))
    planner = PlacoWalkPlannerConfig(**OPTIONS, zmp_margin=0.02).build(context)
    with pytest.raises(SolverError, match="placo_walk"):
        planner.reset(initial_state=standing_state())


@pytest.mark.usefixtures("repo_cwd")
@pytest.mark.skipif(not robot_available("g1"), reason="g1 model absent")
def test_three_second_g1_walk_on_placos_com_stays_up_and_completes_its_steps():
    stack, result = run_short_walk("configs/g1_walk_placo.yaml")
    assert result.success and not result.fell, result.error
    assert result.fallbacks["wbc"] == 0
    walking = result.summary()["walking"]
    assert walking["steps_completed"] == 3
    assert walking["foothold_error_max_m"] < 0.03
    assert 0.0 < walking["angular_momentum_per_mass_max"] < 0.3
    assert 0.0 < walking["com_error_max_m"] < 0.05
    log = result.log
    assert log["com"][-1, 0] - log["com"][0, 0] > 0.5 * stack.config.planner.step_length * 2
    # the reference the stack followed is placo's plan
    rows = slice(100, None)
    np.testing.assert_allclose(log["com_reference"][rows],
                               stack.planner.com_trajectory.sample(log["time"][rows]).com_position, atol=1e-12)


def test_placo_walks_onto_a_step_list():
    footsteps = [{"foot": "left", "x": 0.1, "y": 0.13, "yaw": 0.1}, {"foot": "right", "x": 0.25, "y": -0.1, "yaw": 0.2},
                 {"foot": "left", "x": 0.3, "y": 0.16, "yaw": 0.2}]
    options = {"swing_duration": 0.5, "double_support_s": 0.2, "footsteps": footsteps}
    placo_planner = build(PlacoWalkPlannerConfig(**options))
    walk_planner = build(WalkPlannerConfig(**options))
    for a, b in zip(placo_planner.pattern.steps, walk_planner.pattern.steps, strict=True):
        np.testing.assert_array_equal(a.end, b.end)
    last = placo_planner.pattern.steps[-1]
    end = placo_planner.com_trajectory.sample([last.touchdown_time + 2.0]).com_position[0, :2]
    np.testing.assert_allclose(end, 0.5 * (last.end + placo_planner.pattern.steps[-2].end)[:2], atol=1e-3)
    assert placo_planner.com_trajectory.heading_at(last.touchdown_time) == pytest.approx(0.2)
