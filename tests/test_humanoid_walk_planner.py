"""The walk planner: footsteps (straight, turning, listed), flat-foot swings, LIPM CoM reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import ContactSpec, FloatingMassRobot
from layered_locomotion.config.scenario import ScenarioConfig
from layered_locomotion.config.stack import load_config
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.messages import CentroidalState, RobotState
from layered_locomotion.planning.lipm import LipmComTrajectory
from layered_locomotion.planning.walk_planner_config import WalkPlannerConfig
from layered_locomotion.rotations import yaw_rotation
from layered_locomotion.scheduler.loop import build_stack
from layered_locomotion.testing.models import robot_available

FEET = {"left_foot": np.array([0.0, 0.12, 0.0]), "right_foot": np.array([0.0, -0.12, 0.0])}


def standing_state(*, yaw: float = 0.0) -> RobotState:
    rotation = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0, 0, 1.0]])
    qpos = np.zeros(7)
    qpos[3], qpos[6] = math.cos(yaw / 2), math.sin(yaw / 2)
    return RobotState(
        tick=0,
        time=0.0,
        mass=30.0,
        centroidal=CentroidalState(np.array([0.02, 0.0, 0.7]), np.zeros(3), np.zeros(3)),
        contact_positions={n: rotation @ p for n, p in FEET.items()},
        contact_rotations={n: rotation for n in FEET},
        contacts_active={n: True for n in FEET},
        qpos=qpos,
        qvel=np.zeros(6),
    )


def build_planner(*, yaw: float = 0.0, **options):
    context = BuildContext(robot=FloatingMassRobot(mass=30.0), scenario=ScenarioConfig(), base_dt=0.001,
                           period_ticks=20, rng=np.random.default_rng(0))
    planner = WalkPlannerConfig(**options).build(context)
    planner.reset(initial_state=standing_state(yaw=yaw))
    return planner


def assert_swing_continuous(swing, step) -> None:
    """The swing's velocity and acceleration are its position's derivatives,
    and none of the three jumps, from 50 ms before lift-off to 50 ms after
    touchdown."""
    times = np.linspace(step.lift_time - 0.05, step.touchdown_time + 0.05, 4001)
    dt = times[1] - times[0]
    samples = [swing(t) for t in times]
    position = np.array([s.position for s in samples])
    velocity = np.array([s.velocity for s in samples])
    acceleration = np.array([s.acceleration for s in samples])
    np.testing.assert_allclose(np.gradient(position, dt, axis=0)[2:-2], velocity[2:-2], atol=1e-3)
    np.testing.assert_allclose(np.gradient(velocity, dt, axis=0)[2:-2], acceleration[2:-2], atol=0.05)
    assert np.max(np.abs(np.diff(position, axis=0))) < 1e-3  # no jump
    assert np.max(np.abs(np.diff(velocity, axis=0))) < 5e-3  # C1
    assert np.max(np.abs(np.diff(acceleration, axis=0))) < 0.2  # C2: no acceleration step


def test_footsteps_alternate_and_advance_along_the_heading():
    yaw = 0.3
    planner = build_planner(yaw=yaw, forward_speed=0.25, swing_duration=0.5, double_support_s=0.3, steps=6)
    steps = planner.pattern.steps
    assert [s.contact for s in steps] == ["right_foot", "left_foot"] * 3
    forward = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    length = 0.25 * 0.8
    advances = [float(forward @ (s.end - standing_state(yaw=yaw).contact_positions[s.contact])) for s in steps]
    np.testing.assert_allclose(advances, [length, 2 * length, 3 * length, 4 * length, 5 * length, 5 * length])
    for before, after in zip(steps, steps[1:]):
        assert after.lift_time == pytest.approx(before.touchdown_time + 0.3)  # double support between
    # each step starts where the same foot landed before; the lateral offset is kept
    last_end = {n: p for n, p in standing_state(yaw=yaw).contact_positions.items()}
    for step in steps:
        np.testing.assert_allclose(step.start, last_end[step.contact])
        last_end[step.contact] = step.end
    np.testing.assert_allclose(last_end["left_foot"] - last_end["right_foot"], 0.24 * np.array([-math.sin(yaw), math.cos(yaw), 0]),
                               atol=1e-12)
    # the contact plan: one foot in the air at a time, both down in double support
    plan = planner.contact_plan
    for t in np.arange(0.0, steps[-1].touchdown_time + 1.0, 0.01):
        down = [plan.is_active(n, t) for n in FEET]
        assert any(down)
        assert all(down) == (not any(s.lift_time <= t < s.touchdown_time for s in steps))
    assert planner.com_trajectory.heading_at(2.0) == pytest.approx(yaw)


def test_swing_trajectories_are_continuous_and_flat_at_the_ends():
    planner = build_planner(steps=4, swing_apex=0.06)
    for step in planner.pattern.steps:
        middle = 0.5 * (step.lift_time + step.touchdown_time)
        swing = planner.swings_at(middle)[step.contact]
        assert (swing.start_time, swing.end_time) == (step.lift_time, step.touchdown_time)
        assert_swing_continuous(swing, step)
        np.testing.assert_allclose(swing(step.lift_time).position, step.start, atol=1e-12)
        np.testing.assert_allclose(swing(step.touchdown_time).position, step.end, atol=1e-12)
        np.testing.assert_allclose(swing(step.touchdown_time).velocity, 0.0, atol=1e-12)
        assert swing(middle).position[2] == pytest.approx(0.06)
    # the planner hands each foot the swing it is in or makes next, and none after its last
    last = planner.pattern.steps[-1]
    assert set(planner.swings_at(0.0)) == set(FEET)
    assert last.contact not in planner.swings_at(last.touchdown_time)


def test_com_reference_is_a_consistent_pendulum_that_starts_and_ends_at_rest():
    planner = build_planner(steps=5, forward_speed=0.2)
    com = planner.com_trajectory
    times = np.linspace(0.0, planner.pattern.steps[-1].touchdown_time + 3.0, 60001)
    dt = times[1] - times[0]
    reference = com.sample(times)
    position, velocity, acceleration = reference.com_position, reference.com_velocity, reference.com_acceleration
    np.testing.assert_allclose(np.gradient(position, dt, axis=0)[2:-2], velocity[2:-2], atol=1e-5)
    np.testing.assert_allclose(np.gradient(velocity, dt, axis=0)[2:-2], acceleration[2:-2], atol=2e-3)
    # pendulum dynamics through the ZMP: ẍ = ω² (x − p)
    omega2 = 9.81 / 0.7
    np.testing.assert_allclose(acceleration[:, :2], omega2 * (position[:, :2] - com.zmp(times)), atol=1e-9)
    np.testing.assert_allclose(position[0], [0.02, 0.0, 0.7], atol=1e-12)
    np.testing.assert_allclose(velocity[0], 0.0, atol=1e-12)
    assert np.all(com.sample([-0.1]).com_velocity == 0.0)
    np.testing.assert_allclose(velocity[-1], 0.0, atol=2e-3)
    # it ends over the middle of the final feet, (steps - 1) step lengths ahead
    assert position[-1, 0] == pytest.approx(4 * 0.16, abs=1e-3)
    assert abs(position[-1, 1]) < 0.01
    # it sways towards the stance foot in single support
    first = planner.pattern.steps[0]  # the right foot swings: the CoM is towards the left
    assert com.sample([0.5 * (first.lift_time + first.touchdown_time)]).com_position[0, 1] > 0.02


def test_lipm_rejects_bad_waypoints():
    with pytest.raises(Exception, match="increase"):
        LipmComTrajectory(zmp_times=[0.0, 0.0], zmp_points=[[0, 0], [1, 0]], initial_com=np.zeros(3) + 0.7, height=0.7)


def test_walk_planner_rejects_bad_input():
    with pytest.raises(ValidationError, match="max_step_length"):
        WalkPlannerConfig(forward_speed=1.0)
    robot = FloatingMassRobot(contacts=[ContactSpec(name=n) for n in ("a", "b", "c")])
    context = BuildContext(robot=robot, scenario=ScenarioConfig(), base_dt=0.001, period_ticks=20,
                           rng=np.random.default_rng(0))
    with pytest.raises(ConfigError, match="two feet"):
        WalkPlannerConfig().build(context)


def test_walking_summary_counts_the_steps_made_and_their_foothold_errors():
    planner = build_planner(steps=3)
    steps = planner.pattern.steps
    time = np.arange(0.0, steps[-1].touchdown_time + 0.05, 0.001)  # the last step's foot has not settled
    n = time.size
    log = {"time": time, "com": np.zeros((n, 3)), "com_reference": np.zeros((n, 3)), "angular_momentum": np.zeros((n, 3))}
    log["com"][100, 1] = 0.04
    log["angular_momentum"][200] = [0.0, 3.0, 4.0]  # 5 kg m²/s on 30 kg
    for name, start in FEET.items():
        log[f"contact/{name}"] = np.tile(start, (n, 1))
        log[f"active/{name}"] = np.ones(n, dtype=bool)
    first, second = steps[0], steps[1]
    after = time >= first.touchdown_time
    log[f"contact/{first.contact}"][after] = first.end + np.array([0.03, 0.04, 0.0])  # 5 cm off
    log[f"active/{second.contact}"][:] = False  # never comes down
    summary = planner.run_summary(log)["walking"]
    assert summary["steps_completed"] == 1
    assert summary["foothold_error_max_m"] == pytest.approx(0.05)
    assert summary["foothold_error_mean_m"] == pytest.approx(0.05)
    assert summary["angular_momentum_per_mass_max"] == pytest.approx(5.0 / 30.0)
    assert summary["com_error_max_m"] == pytest.approx(0.04)


def test_step_adjustment_moves_the_swinging_foot_where_the_pendulum_goes():
    planner = build_planner(steps=4, step_adjustment=True, max_adjustment=0.5)
    steps_before = planner.pattern.steps
    first = steps_before[0]  # the right foot swings
    time = first.lift_time + 0.1
    reference = planner.com_trajectory
    position, velocity, _ = reference.horizontal([time])
    omega = reference.omega
    pushed = np.array([0.0, -0.15])  # [m/s] sideways, away from the stance foot
    state = standing_state()
    com = np.array([position[0, 0], position[0, 1], 0.7])
    state = RobotState(
        tick=0, time=time, mass=30.0,
        centroidal=CentroidalState(com, 30.0 * np.array([*(velocity[0] + pushed), 0.0]), np.zeros(3)),
        contact_positions=state.contact_positions, contact_rotations=state.contact_rotations,
        contacts_active=state.contacts_active,
    )
    before = planner.swings_at(time)["right_foot"].sample(time)
    output = planner.step(state, tick=int(time * 1000), time=time)
    expected = pushed / omega * math.exp(omega * (first.touchdown_time - time))
    moved = planner.pattern.steps
    assert planner.adjustments == 1
    for old, new in zip(steps_before, moved):
        np.testing.assert_allclose(new.end[:2] - old.end[:2], expected, atol=1e-9)  # this step and all later ones
        np.testing.assert_allclose(new.end[2], old.end[2])
    # the swing continues from where it was and lands on the moved footstep
    swing = output.swing_trajectories["right_foot"]
    np.testing.assert_allclose(swing.sample(time).position, before.position + 0.0, atol=np.abs(expected).max())
    np.testing.assert_allclose(swing.sample(first.touchdown_time).position, moved[0].end, atol=1e-12)
    np.testing.assert_allclose(swing.sample(first.touchdown_time).velocity, 0.0, atol=1e-12)
    assert output.contact_plan.active_phase("right_foot", first.touchdown_time).position[1] == pytest.approx(moved[0].end[1])
    # the CoM reference restarts from the measured CoM and velocity
    replanned = output.com_trajectory.sample([time])
    np.testing.assert_allclose(replanned.com_position[0, :2], com[:2], atol=1e-12)
    np.testing.assert_allclose(replanned.com_velocity[0, :2], velocity[0] + pushed, atol=1e-9)
    # a step moves once
    planner.step(state, tick=int(time * 1000) + 20, time=time + 0.02)
    assert planner.adjustments == 1


def test_step_adjustment_keeps_the_feet_apart():
    planner = build_planner(steps=4, step_adjustment=True, min_step_width=0.2)
    first = planner.pattern.steps[0]  # the right foot swings, the left stands at y = 0.12
    time = first.lift_time + 0.1
    position, velocity, _ = planner.com_trajectory.horizontal([time])
    state = standing_state()
    state = RobotState(
        tick=0, time=time, mass=30.0,
        centroidal=CentroidalState(np.array([*position[0], 0.7]), 30.0 * np.array([*(velocity[0] + [0.0, 0.5]), 0.0]),
                                   np.zeros(3)),
        contact_positions=state.contact_positions, contact_rotations=state.contact_rotations,
        contacts_active=state.contacts_active,
    )
    planner.step(state, tick=int(time * 1000), time=time)
    assert planner.pattern.steps[0].end[1] == pytest.approx(0.12 - 0.2)


# ---------------------------------------------------------------------------- turns and step lists


def arc_frames(*, heading: float, step_length: float, step_yaw: float, count: int) -> list[tuple[np.ndarray, float]]:
    """The walk's frame (position of the feet's midpoint, yaw) after 0..count moves along the arc."""
    frames = [(np.zeros(3), heading)]
    for _ in range(count):
        position, yaw = frames[-1]
        chord = yaw + 0.5 * step_yaw
        frames.append((position + step_length * np.array([math.cos(chord), math.sin(chord), 0.0]), yaw + step_yaw))
    return frames


def test_a_turning_walk_lands_each_foot_on_the_arc_turned_with_the_frame():
    yaw0, yaw_rate, period = 0.3, 0.25, 0.7
    planner = build_planner(yaw=yaw0, forward_speed=0.2, yaw_rate=yaw_rate, swing_duration=0.5, double_support_s=0.2,
                            steps=5)
    step_yaw, length = yaw_rate * period, 0.2 * period
    frames = arc_frames(heading=yaw0, step_length=length, step_yaw=step_yaw, count=4)
    steps = planner.pattern.steps
    assert [s.contact for s in steps] == ["right_foot", "left_foot"] * 2 + ["right_foot"]
    for j, step in enumerate(steps):
        position, yaw = frames[j + 1 if j < 4 else j]
        assert step.yaw == pytest.approx(yaw, abs=1e-12)
        lateral = FEET[step.contact][1]  # the foot keeps its offset from the midpoint, in the turned frame
        expected = position + np.array([-math.sin(yaw), math.cos(yaw), 0.0]) * lateral
        np.testing.assert_allclose(step.end, expected, atol=1e-12)
    # the walk ends with the feet side by side, turned by (steps - 1) step yaws
    final = {s.contact: s for s in steps}
    assert final["left_foot"].yaw == pytest.approx(final["right_foot"].yaw) == pytest.approx(yaw0 + 4 * step_yaw)
    np.testing.assert_allclose(yaw_rotation(yaw0 + 4 * step_yaw).T @ (final["left_foot"].end - final["right_foot"].end),
                               [0.0, 0.24, 0.0], atol=1e-12)
    # the soles stand at their steps' yaw; before its first step a foot keeps the heading at reset
    plan = planner.contact_plan
    for step in steps:
        np.testing.assert_allclose(plan.active_phase(step.contact, step.touchdown_time + 0.01).rotation,
                                   yaw_rotation(step.yaw), atol=1e-12)
    np.testing.assert_allclose(plan.active_phase("left_foot", 0.0).rotation, yaw_rotation(yaw0), atol=1e-12)
    # the CoM reference's heading follows the feet: the mean of their yaws, turning only while a foot swings
    com = planner.com_trajectory
    assert com.heading_at(0.0) == pytest.approx(yaw0)
    assert com.heading_at(steps[-1].touchdown_time + 1.0) == pytest.approx(yaw0 + 4 * step_yaw)
    for before, after in zip(steps, steps[1:]):
        between = 0.5 * (before.touchdown_time + after.lift_time)
        assert com.yaw_rate_at(between) == 0.0
        yaws = {s.contact: s.yaw for s in steps if s.touchdown_time <= between}
        assert com.heading_at(between) == pytest.approx(0.5 * sum(yaws.get(n, yaw0) for n in FEET))
    times = np.linspace(0.0, steps[-1].touchdown_time + 0.5, 20001)
    dt = times[1] - times[0]
    heading = np.array([com.heading_at(t) for t in times])
    rate = np.array([com.yaw_rate_at(t) for t in times])
    np.testing.assert_allclose(np.gradient(heading, dt)[1:-1], rate[1:-1], atol=1e-4)
    assert np.max(np.abs(np.diff(rate))) < 5.0 * dt  # no yaw rate step: yaw acceleration under 5 rad/s²
    assert np.all(np.diff(heading) >= 0.0)
    # the ZMP path sits on each stance sole
    first = steps[0]
    zmp = com.zmp([0.5 * (first.lift_time + first.touchdown_time)])[0]
    np.testing.assert_allclose(zmp, standing_state(yaw=yaw0).contact_positions["left_foot"][:2], atol=1e-12)


def test_swings_stay_continuous_across_a_turn():
    planner = build_planner(forward_speed=0.15, yaw_rate=-0.3, swing_duration=0.5, double_support_s=0.2, steps=4)
    plan = planner.contact_plan
    for step in planner.pattern.steps:
        swing = planner.swings_at(0.5 * (step.lift_time + step.touchdown_time))[step.contact]
        # from the stance it lifts off to the stance it lands in
        np.testing.assert_allclose(swing(step.lift_time).position, plan.active_phase(step.contact, step.lift_time - 1e-3).position,
                                   atol=1e-12)
        np.testing.assert_allclose(swing(step.touchdown_time).position,
                                   plan.active_phase(step.contact, step.touchdown_time + 1e-3).position, atol=1e-12)
        assert_swing_continuous(swing, step)
        assert np.linalg.norm(step.end[:2] - step.start[:2]) > 0.05  # it does move (and turn)
    assert planner.pattern.steps[-1].yaw == pytest.approx(-0.3 * 0.7 * 3)


def test_a_step_list_is_placed_in_the_start_frame():
    yaw0 = 0.4
    footsteps = [{"foot": "left", "x": 0.1, "y": 0.13, "yaw": 0.1}, {"foot": "right", "x": 0.25, "y": -0.1, "yaw": 0.2},
                 {"foot": "left", "x": 0.3, "y": 0.16, "yaw": 0.2}]
    planner = build_planner(yaw=yaw0, footsteps=footsteps, swing_duration=0.5, double_support_s=0.2)
    steps = planner.pattern.steps
    assert [s.contact for s in steps] == ["left_foot", "right_foot", "left_foot"]
    rotation = yaw_rotation(yaw0)
    for step, entry in zip(steps, footsteps):
        np.testing.assert_allclose(step.end, rotation @ np.array([entry["x"], entry["y"], 0.0]), atol=1e-12)
        assert step.yaw == pytest.approx(yaw0 + entry["yaw"])
    assert steps[1].lift_time == pytest.approx(steps[0].touchdown_time + 0.2)
    assert planner.com_trajectory.heading_at(steps[-1].touchdown_time) == pytest.approx(yaw0 + 0.2)


@pytest.mark.parametrize(
    ("footsteps", "options", "message"),
    [
        ([{"foot": "left", "x": 0.1, "y": 0.12}, {"foot": "left", "x": 0.2, "y": 0.12}], {},
         r"footsteps\[1\]: the left foot steps twice in a row"),
        ([{"foot": "right", "x": 0.1, "y": -0.12}, {"foot": "left", "x": 0.6, "y": 0.12}], {},
         r"footsteps\[1\]: the left foot lands 0.500 m ahead .* max_step_length"),
        ([{"foot": "right", "x": 0.1, "y": -0.12}, {"foot": "left", "x": 0.2, "y": 0.12},
          {"foot": "right", "x": 0.3, "y": 0.2}], {},
         r"footsteps\[2\]: the right foot lands -0.080 m to the right of the left foot, less than min_step_width"),
        ([{"foot": "right", "x": 0.1, "y": -0.12}, {"foot": "left", "x": 0.2, "y": 0.12, "yaw": 0.6}], {},
         r"footsteps\[1\]: the left foot turns 0.600 rad .* max_step_yaw"),
        ([{"foot": "right", "x": 0.1, "y": -0.12}], {"forward_speed": 0.2},
         "forward_speed cannot be given with it"),
    ],
)
def test_a_bad_step_list_is_refused_naming_the_entry(footsteps, options, message):
    with pytest.raises(ValidationError, match=message):
        WalkPlannerConfig(footsteps=footsteps, **options)


def test_the_first_listed_step_is_checked_against_the_foot_it_stands_on():
    with pytest.raises(ConfigError, match=r"planner.footsteps\[0\]: the right foot lands 0.450 m ahead"):
        build_planner(footsteps=[{"foot": "right", "x": 0.45, "y": -0.12}])
    with pytest.raises(ConfigError, match=r"planner.footsteps\[0\]: the left foot lands 0.020 m to the left"):
        build_planner(footsteps=[{"foot": "left", "x": 0.1, "y": -0.1}])


def test_a_turn_too_fast_for_the_step_is_refused():
    with pytest.raises(ValidationError, match="turns 0.700 rad per step, more than max_step_yaw"):
        WalkPlannerConfig(yaw_rate=1.0, swing_duration=0.5, double_support_s=0.2)


@pytest.mark.usefixtures("repo_cwd")
@pytest.mark.skipif(not robot_available("g1"), reason="g1 model absent")
def test_g1_turns_while_walking_in_mujoco():
    config = load_config(
        "configs/g1_walk.yaml",
        overrides=["schedule.duration_s=3.6", "planner.start_time=0.5", "planner.shift_s=0.4", "planner.steps=4",
                   "planner.yaw_rate=0.3", "scenario.pushes=[]"],
    )
    stack = build_stack(config)
    result = stack.run()
    assert result.success and not result.fell, result.error
    steps = stack.planner.pattern.steps
    walking = result.summary()["walking"]
    assert walking["steps_completed"] == 4
    assert walking["foothold_error_max_m"] < 0.03
    # the soles and the base turned with the walk's frame: 3 step yaws of 0.21 rad
    assert steps[-1].yaw == pytest.approx(3 * 0.3 * 0.7)
    w, x, y, z = result.log["base_quaternion"][-1]
    assert math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) == pytest.approx(steps[-1].yaw, abs=0.08)
    assert 0.0 < walking["angular_momentum_per_mass_max"] < 0.3
