"""Aliengo trotting: a short closed loop on flat ground, and the commanded
heading reaching the whole-body controller's base-orientation task."""

from __future__ import annotations

import math

import numpy as np
import pytest

from layered_locomotion.config.stack import load_config
from layered_locomotion.messages import MpcSolution
from layered_locomotion.rotations import yaw_of
from layered_locomotion.scheduler.loop import build_layer, build_stack
from layered_locomotion.testing.fakes import constant_mpc

pytestmark = pytest.mark.usefixtures("repo_cwd")

FLAT = "configs/aliengo_trot_flat.yaml"


def test_short_flat_trot_stays_up_and_moves_at_the_commanded_speed():
    config = load_config(FLAT, overrides=["schedule.duration_s=3.0", "mpc.kind=stable"])
    result = build_stack(config).run()
    assert result.success and not result.fell, result.error
    time, com = result.log["time"], result.log["com"]
    walking = time >= config.planner.start_time + 1.0  # after the first cycles
    span = time[walking][-1] - time[walking][0]
    speed = (com[walking][-1, 0] - com[walking][0, 0]) / span
    assert speed == pytest.approx(config.planner.forward_speed, rel=0.25)
    assert abs(com[-1, 1]) < 0.1  # no sideways drift
    reference = result.log["com_reference"]
    assert np.nanmean(np.abs(com[:, 2] - reference[:, 2])) < 0.01  # CoM height tracked
    assert result.fallbacks["wbc"] == 0


def _still_mpc(state, corners, *, tick: int) -> MpcSolution:
    """An MPC 'solution' holding the robot's weight still, spread over all corners."""
    count = sum(len(c) for c in corners.values())
    return constant_mpc(state, corners, tick=tick, force_per_corner=np.array([0.0, 0.0, 9.81 * state.mass / count]))


@pytest.mark.parametrize("yaw_rate", [0.2, -0.2])
def test_commanded_heading_reaches_the_base_orientation_task(yaw_rate):
    config = load_config(FLAT, overrides=[f"planner.yaw_rate={yaw_rate}"])
    rng = np.random.default_rng(0)
    sim, planner, wbc = (build_layer(config, layer, rng=rng) for layer in ("sim", "planner", "wbc"))
    state = sim.reset()
    planner.reset(initial_state=state)
    wbc.reset(initial_state=state)
    start = config.planner.start_time
    for time in (0.0, start + 1.5, start + 7.0):
        tick = int(round(time * 1000))
        plan = planner.step(state, tick=tick, time=time)
        expected = yaw_rate * max(time - start, 0.0)
        # The plan carries the heading ...
        assert plan.com_trajectory.heading_at(time) == pytest.approx(expected)
        # ... and the WBC's orientation target follows it, at later WBC ticks too.
        for offset in (0.0, 0.015):
            wbc.step(state, plan, _still_mpc(state, wbc.robot.corners(), tick=tick), tick=tick, time=time + offset)
            heading = yaw_rate * max(time + offset - start, 0.0)
            reference = wbc.task("base_orientation").orientation
            assert math.remainder(yaw_of(reference) - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
            assert np.allclose(reference[:, 2], [0.0, 0.0, 1.0])  # upright
            rate = yaw_rate if time + offset >= start else 0.0
            np.testing.assert_allclose(wbc.task("base_orientation").angular_velocity, [0.0, 0.0, rate])
    assert wbc.fallback_count == 0


@pytest.mark.parametrize("yaw_rate", [0.2, -0.2])
def test_standing_robot_turns_at_the_planned_yaw_rate(yaw_rate):
    """Closed loop (WBC at 200 Hz, MuJoCo): a plan turning in place at ``yaw_rate``
    yaws the standing base in that direction at close to that rate within 0.3 s.
    Without the rate in the base task (orientation error alone) the base reaches
    less than half the rate by then (0.086 of 0.2 rad/s measured)."""
    from dataclasses import replace

    import pinocchio as pin

    from layered_locomotion.planning.velocity_reference import HeightProfile, VelocityCommandTrajectory
    from layered_locomotion.testing.stacks import build_layer_from_dict, standing_stack_dict

    data = standing_stack_dict("aliengo")
    sim, planner, wbc = (build_layer_from_dict(data, layer) for layer in ("sim", "planner", "wbc"))
    state = sim.reset()
    planner.reset(initial_state=state)
    wbc.reset(initial_state=state)
    com = state.centroidal.com_position
    plan = replace(planner.step(state, tick=0, time=0.0), com_trajectory=VelocityCommandTrajectory(
        start_time=0.0, origin=com, heading=0.0, body_velocity=(0.0, 0.0), yaw_rate=yaw_rate,
        height=HeightProfile.constant(float(com[2]))))  # all feet stay down (the stand plan's contacts)
    for tick in range(300):
        if tick % 5 == 0:
            command = wbc.step(state, plan, _still_mpc(state, wbc.robot.corners(), tick=tick), tick=tick, time=tick * 1e-3)
        state = sim.step(command, tick=tick, time=tick * 1e-3)
    assert not state.fallen and wbc.fallback_count == 0
    w, x, y, z = state.qpos[3:7]
    rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
    measured_rate = (rotation @ state.qvel[3:6])[2]  # MuJoCo's free-joint angular velocity is in the body frame
    assert 0.7 * abs(yaw_rate) < math.copysign(1.0, yaw_rate) * measured_rate < 1.1 * abs(yaw_rate)  # 0.17 measured
    heading = yaw_of(rotation)
    assert 0.4 * abs(yaw_rate) * 0.3 < math.copysign(1.0, yaw_rate) * heading < abs(yaw_rate) * 0.3  # 0.035 of 0.06


def test_planned_pitch_reaches_the_base_orientation_task():
    from dataclasses import replace

    from layered_locomotion.planning.velocity_reference import HeightProfile, VelocityCommandTrajectory

    config = load_config(FLAT, overrides=["planner.yaw_rate=0.2"])
    rng = np.random.default_rng(0)
    sim, planner, wbc = (build_layer(config, layer, rng=rng) for layer in ("sim", "planner", "wbc"))
    state = sim.reset()
    planner.reset(initial_state=state)
    wbc.reset(initial_state=state)
    plan = planner.step(state, tick=2000, time=2.0)
    assert plan.com_trajectory.pitch_at(2.0) == 0.0  # flat ground: level
    # The same trajectory with a constant pitch profile (as the gait planner's on stairs).
    trajectory = plan.com_trajectory
    pitched = VelocityCommandTrajectory(
        start_time=trajectory.start_time,
        origin=trajectory.origin,
        heading=trajectory.heading,
        body_velocity=(trajectory.vx, trajectory.vy),
        yaw_rate=trajectory.yaw_rate,
        height=trajectory.height,
        pitch=HeightProfile.constant(0.15),
    )
    tilted = replace(plan, com_trajectory=pitched)
    wbc.step(state, tilted, _still_mpc(state, wbc.robot.corners(), tick=2000), tick=2000, time=2.0)
    reference = wbc.task("base_orientation").orientation
    yaw = 0.2 * 1.5
    assert math.remainder(yaw_of(reference) - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    forward = reference[:, 0]  # the body's x axis: along the heading, tilted nose down by the pitch
    np.testing.assert_allclose(forward, [math.cos(yaw) * math.cos(0.15), math.sin(yaw) * math.cos(0.15), -math.sin(0.15)])
