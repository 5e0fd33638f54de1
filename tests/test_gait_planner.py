"""Quadruped planning: gait timing, footholds, swing continuity, CoM reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import ContactSpec, FloatingMassRobot
from layered_locomotion.config.scenario import ScenarioConfig
from layered_locomotion.exceptions import ConfigError, InfeasibleRequestError
from layered_locomotion.messages import CentroidalState, RobotState
from layered_locomotion.planning.gait import TROT_OFFSETS, PeriodicGait
from layered_locomotion.planning.gait_planner_config import GaitPlannerConfig
from layered_locomotion.planning.quintic import QuinticSpline
from layered_locomotion.planning.swing import SwingTrajectory
from layered_locomotion.planning.velocity_reference import VelocityCommandTrajectory

HIPS = {"FL": (0.24, 0.13), "FR": (0.24, -0.13), "RL": (-0.24, 0.13), "RR": (-0.24, -0.13)}


def test_trot_schedule():
    gait = PeriodicGait(offsets=TROT_OFFSETS, frequency=2.0, duty_factor=0.6, start_time=1.0)
    assert gait.period == 0.5 and gait.stance_duration == pytest.approx(0.3)
    for name in TROT_OFFSETS:
        assert gait.in_stance(name, 0.99)  # everyone stands before the start
    # FL/RR lift at 1.3, touch down at 1.5; FR/RL lift at 1.05, touch down at 1.25
    assert gait.in_stance("FL", 1.29) and not gait.in_stance("FL", 1.31) and gait.in_stance("FL", 1.5)
    assert not gait.in_stance("FR", 1.06) and gait.in_stance("FR", 1.25)
    np.testing.assert_allclose(gait.stance_intervals("FL", 0.0, 2.0), [(-math.inf, 1.3), (1.5, 1.8), (2.0, 2.3)])
    np.testing.assert_allclose(gait.stance_intervals("FR", 1.1, 2.0)[0], (1.25, 1.55))
    # diagonal pairs never swing together with the other pair (duty > 0.5: overlap in stance)
    for t in np.linspace(1.0, 3.0, 401):
        swinging = [n for n in TROT_OFFSETS if not gait.in_stance(n, t)]
        assert set(swinging) in (set(), {"FL", "RR"}, {"FR", "RL"})
    # stance fraction over whole cycles equals the duty factor
    times = np.linspace(2.0, 4.0, 20001)[:-1]
    assert np.mean([gait.in_stance("RL", t) for t in times]) == pytest.approx(0.6, abs=1e-3)
    with pytest.raises(InfeasibleRequestError, match="duty factor"):
        PeriodicGait(offsets=TROT_OFFSETS, frequency=2.0, duty_factor=1.2)


def test_swing_trajectory_is_continuous_and_clears_the_apex():
    swing = SwingTrajectory(start_time=1.0, end_time=1.2, start=np.array([0.0, 0.1, 0.0]),
                            end=np.array([0.15, 0.12, 0.05]), apex=0.08)
    times = np.linspace(0.95, 1.25, 3001)
    samples = [swing(t) for t in times]
    positions = np.array([s.position for s in samples])
    velocities = np.array([s.velocity for s in samples])
    dt = times[1] - times[0]
    assert np.max(np.abs(np.diff(positions, axis=0))) < 0.01  # no jumps
    np.testing.assert_allclose(np.gradient(positions, dt, axis=0)[5:-5], velocities[5:-5], atol=2e-2)
    assert np.max(np.abs(np.diff(velocities, axis=0))) < 0.05  # continuous velocity
    np.testing.assert_allclose(swing(1.0).position, [0.0, 0.1, 0.0])
    np.testing.assert_allclose(swing(1.2).position, [0.15, 0.12, 0.05])
    np.testing.assert_allclose(swing(1.0).velocity, 0, atol=1e-12)
    np.testing.assert_allclose(swing(1.2).velocity, 0, atol=1e-12)
    assert swing(1.1).position[2] == pytest.approx(0.13)


def test_velocity_reference_derivatives():
    height = QuinticSpline([0.0, 1.0], [[0, 0, 0.4], [0, 0, 0.45]])
    reference = VelocityCommandTrajectory(start_time=0.2, origin=np.array([1.0, 2.0, 0.4]), heading=0.3,
                                          body_velocity=(0.3, 0.05), yaw_rate=0.2, height=height)
    t = np.linspace(0.25, 3.0, 200)
    h = 1e-5
    mid, plus, minus = reference.sample(t), reference.sample(t + h), reference.sample(t - h)
    np.testing.assert_allclose((plus.com_position - minus.com_position) / (2 * h), mid.com_velocity, atol=1e-6)
    np.testing.assert_allclose((plus.com_velocity - minus.com_velocity) / (2 * h), mid.com_acceleration, atol=1e-5)
    speed = np.linalg.norm(mid.com_velocity[:, :2], axis=1)
    np.testing.assert_allclose(speed, np.hypot(0.3, 0.05))
    np.testing.assert_allclose(reference.sample([0.2]).com_position[0, :2], [1.0, 2.0])


def quadruped_state(*, velocity=(0.0, 0.0, 0.0), time=0.0) -> RobotState:
    com = np.array([0.0, 0.0, 0.4])
    feet = {n: np.array([x, y, 0.0]) for n, (x, y) in HIPS.items()}
    return RobotState(
        tick=int(round(time * 1000)), time=time, mass=20.0,
        centroidal=CentroidalState(com, 20.0 * np.asarray(velocity), np.zeros(3)),
        contact_positions=feet, contact_rotations={n: np.eye(3) for n in feet},
        contacts_active={n: True for n in feet},
    )


def build_planner(**options):
    robot = FloatingMassRobot(mass=20.0, contacts=[ContactSpec(name=n, corners=[(0, 0, 0)]) for n in HIPS])
    context = BuildContext(robot=robot, scenario=ScenarioConfig(), base_dt=0.001, period_ticks=10,
                           rng=np.random.default_rng(0))
    return GaitPlannerConfig(**options).build(context)


def test_footholds_follow_the_command_and_the_capture_point():
    planner = build_planner(forward_speed=0.3, start_time=0.0, frequency=2.0, duty_factor=0.6)
    planner.reset(initial_state=quadruped_state())
    plan = planner.step(quadruped_state(velocity=(0.3, 0, 0), time=0.31), tick=310, time=0.31)
    # FL lifted at 0.3 and lands at 0.5; mid-stance 0.65: reference moved 0.3 * 0.34 m
    phase = plan.contact_plan.current_or_next_phase("FL", 0.31)
    assert phase.start_time == pytest.approx(0.5)
    assert phase.position[0] == pytest.approx(HIPS["FL"][0] + 0.3 * (0.65 - 0.31), abs=1e-9)
    assert phase.position[1] == pytest.approx(HIPS["FL"][1])
    assert "FL" in plan.swing_trajectories and "FR" not in plan.swing_trajectories
    # moving faster than commanded: the foot is placed further ahead (capture point)
    fast = planner.step(quadruped_state(velocity=(0.5, 0, 0), time=0.31), tick=310, time=0.31)
    extra = fast.contact_plan.current_or_next_phase("FL", 0.31).position[0] - phase.position[0]
    assert extra == pytest.approx(math.sqrt(0.4 / 9.81) * 0.2, rel=1e-6)
    # a stance foot stays where it is measured
    assert plan.contact_plan.active_phase("FR", 0.31).position == pytest.approx(np.array([*HIPS["FR"], 0.0]))


def test_gait_needs_the_right_contacts():
    robot = FloatingMassRobot()  # left_foot / right_foot
    context = BuildContext(robot=robot, scenario=ScenarioConfig(), base_dt=0.001, period_ticks=10,
                           rng=np.random.default_rng(0))
    with pytest.raises(ConfigError, match="needs contacts"):
        GaitPlannerConfig().build(context)
