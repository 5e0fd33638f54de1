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


# ---------------------------------------------------------------- height, heading, path


def test_height_reference_is_continuous_and_converges_when_replanned():
    from layered_locomotion.planning.velocity_reference import HeightProfile

    # Restarted every planner period from the previous profile's state, as the planner does.
    profile, z, v = HeightProfile.constant(0.40), [], []
    for t in np.arange(0.0, 1.5, 0.02):
        height, rate = profile.state(t)
        z.append(height), v.append(rate)
        profile = HeightProfile(start_time=t, height=height, velocity=rate, target=0.45, settle_s=0.5)
    z, v = np.array(z), np.array(v)
    assert z[25] == pytest.approx(0.45, abs=0.1 * 0.05)  # ~91 % of the step after settle_s
    assert z[-1] == pytest.approx(0.45, abs=5e-4)
    assert np.all(np.diff(z) >= -1e-12) and np.max(z) <= 0.45 + 1e-9  # critically damped: no overshoot
    sample = profile.sample([1.6, 1.7])
    np.testing.assert_allclose(np.gradient(sample.com_position[:, 2], 0.1), sample.com_velocity[:, 2], atol=1e-3)


def test_planner_height_target_is_reached_while_walking():
    planner = build_planner(forward_speed=0.0, start_time=0.0, com_height=0.45, height_blend_s=0.5)
    planner.reset(initial_state=quadruped_state())
    for tick in range(0, 1001, 20):
        plan = planner.step(quadruped_state(time=tick / 1000), tick=tick, time=tick / 1000)
    assert plan.com_trajectory.sample([1.0]).com_position[0, 2] == pytest.approx(0.45, abs=1e-3)


def test_velocity_reference_path_terms():
    height = QuinticSpline([0.0, 1.0], [[0, 0, 0.4], [0, 0, 0.45]])
    reference = VelocityCommandTrajectory(start_time=0.2, origin=np.array([1.0, 2.0, 0.4]), heading=0.3,
                                          body_velocity=(0.3, 0.05), yaw_rate=0.2, height=height,
                                          path_offset=np.array([0.0, 0.05]), path_rate=2.0)
    t = np.linspace(0.25, 3.0, 200)
    h = 1e-5
    mid, plus, minus = reference.sample(t), reference.sample(t + h), reference.sample(t - h)
    np.testing.assert_allclose((plus.com_position - minus.com_position) / (2 * h), mid.com_velocity, atol=1e-6)
    np.testing.assert_allclose((plus.com_velocity - minus.com_velocity) / (2 * h), mid.com_acceleration, atol=1e-5)
    np.testing.assert_allclose(reference.horizontal(t), mid.com_position[:, :2], atol=1e-12)
    # The path offset is reached, on top of the commanded motion.
    plain = VelocityCommandTrajectory(start_time=0.2, origin=np.array([1.0, 2.0, 0.4]), heading=0.3,
                                      body_velocity=(0.3, 0.05), yaw_rate=0.2, height=height)
    offset = reference.sample([6.0]).com_position[0, :2] - plain.sample([6.0]).com_position[0, :2]
    np.testing.assert_allclose(offset, [0.0, 0.05], atol=1e-6)
    assert reference.heading_at(1.2) == pytest.approx(0.5) and reference.yaw_rate_at(1.2) == 0.2
    assert reference.yaw_rate_at(0.1) == 0.0


def test_plan_carries_the_commanded_heading():
    planner = build_planner(forward_speed=0.2, yaw_rate=-0.2, start_time=0.5)
    planner.reset(initial_state=quadruped_state())
    plan = planner.step(quadruped_state(time=2.5), tick=2500, time=2.5)
    assert plan.com_trajectory.heading_at(2.5) == pytest.approx(-0.4)
    assert plan.com_trajectory.heading_at(3.0) == pytest.approx(-0.5)
    assert plan.com_trajectory.yaw_rate_at(2.5) == pytest.approx(-0.2)


def test_lateral_path_tracking_pulls_the_reference_back():
    planner = build_planner(forward_speed=0.3, start_time=0.0, path_gain=1.0, path_leash=0.2)
    planner.reset(initial_state=quadruped_state())
    planner.step(quadruped_state(time=0.0), tick=0, time=0.0)
    pushed = quadruped_state(velocity=(0.3, 0.0, 0.0), time=0.02)
    pushed = pushed.__class__(**{**pushed.__dict__, "centroidal": CentroidalState(
        np.array([0.006, 0.05, 0.4]), 20.0 * np.array([0.3, 0.0, 0.0]), np.zeros(3))})
    plan = planner.step(pushed, tick=20, time=0.02)
    ahead = plan.com_trajectory.sample([3.0]).com_position[0]
    assert ahead[1] == pytest.approx(0.0, abs=0.01)  # back on the commanded path y = 0
    assert ahead[0] == pytest.approx(0.006 + 0.3 * 2.98, abs=1e-6)  # no catching up along it
    free = build_planner(forward_speed=0.3, start_time=0.0)  # path_gain 0: from the measured CoM
    free.reset(initial_state=quadruped_state())
    free.step(quadruped_state(time=0.0), tick=0, time=0.0)
    assert free.step(pushed, tick=20, time=0.02).com_trajectory.sample([3.0]).com_position[0, 1] == pytest.approx(0.05)


# ---------------------------------------------------------------- swing shapes


def test_swing_lift_and_touchdown_speeds_and_step_shape():
    start, end = np.array([0.0, 0.1, 0.03]), np.array([0.15, 0.1, 0.11])
    swing = SwingTrajectory(start_time=1.0, end_time=1.2, start=start, end=end, apex=0.05,
                            obstacle_height=0.13, lift_velocity=0.3, touchdown_velocity=0.2,
                            rise_fraction=0.4, fall_fraction=0.45, move_start=0.1, move_end=0.75)
    assert swing.top == pytest.approx(0.13 + 0.05)  # above the obstacle, not just the ends
    np.testing.assert_allclose(swing(1.0).velocity, [0.0, 0.0, 0.3], atol=1e-12)
    np.testing.assert_allclose(swing(1.2).velocity, [0.0, 0.0, -0.2], atol=1e-12)
    np.testing.assert_allclose(swing(1.2).position, end, atol=1e-12)
    # No horizontal motion before move_start; the foot is at its top while it moves over the middle.
    assert swing(1.015).position[0] == pytest.approx(0.0)
    assert swing(1.1).position[2] == pytest.approx(swing.top)
    assert swing(1.15).position[0] == pytest.approx(0.15)  # done moving before it comes down
    times = np.linspace(1.0, 1.2, 2001)
    samples = [swing(t) for t in times]
    positions = np.array([s.position for s in samples])
    velocities = np.array([s.velocity for s in samples])
    dt = times[1] - times[0]
    np.testing.assert_allclose(np.gradient(positions, dt, axis=0)[3:-3], velocities[3:-3], atol=2e-2)
    assert np.max(np.abs(np.diff(velocities, axis=0))) < 0.05
    with pytest.raises(ValueError, match="fractions"):
        SwingTrajectory(start_time=0, end_time=1, start=start, end=end, apex=0.05, rise_fraction=0.7, fall_fraction=0.5)


# ---------------------------------------------------------------- footholds on stairs


def _pyramid_selector(**options):
    from layered_locomotion.config.scenario import PyramidStairsTerrain
    from layered_locomotion.planning.footholds import FootholdSelector
    from layered_locomotion.terrain import TerrainHeight, terrain_boxes

    terrain = PyramidStairsTerrain(rise=0.08, go=0.6, levels=3, top_size=0.6, center=(1.95, 0.0))
    height = TerrainHeight(terrain_boxes(terrain, np.random.default_rng(0)))  # risers at x = 0.45, 1.05, 1.65, ...
    rules = dict(flat_radius=0.06, level_tolerance=0.01, thigh_length=0.25, calf_length=0.25,
                 leg_clearance=0.04, max_shift=0.15)
    return FootholdSelector(height, **{**rules, **options}), height


def test_footholds_keep_off_step_edges():
    selector, height = _pyramid_selector()
    # A nominal foothold 2 cm before the riser at x = 1.05: moved onto level ground.
    moved = selector.select("FL", 1.0, np.array([1.03, 0.0]), 0.0, foot_height=0.0265)
    assert abs(moved[0] - 1.05) >= 0.06 - 1e-9 and selector.level(moved)
    # Level ground far from edges: unchanged.
    np.testing.assert_allclose(selector.select("FL", 1.0, np.array([0.75, 0.0]), 0.0, foot_height=0.0265), [0.75, 0.0])
    # Flat ground: the selector is off.
    from layered_locomotion.planning.footholds import FootholdSelector
    from layered_locomotion.terrain import TerrainHeight

    flat = FootholdSelector(TerrainHeight([]), flat_radius=0.06, level_tolerance=0.01, thigh_length=0.25,
                            calf_length=0.25, leg_clearance=0.04, max_shift=0.15)
    assert not flat.enabled


def test_stepping_down_a_ledge_needs_room_for_the_shin():
    selector, height = _pyramid_selector()
    top = 3 * 0.08 + 0.0265  # foot centre on the top platform (x in [1.65, 2.25])
    hip = np.array([2.25, 0.0, top + 0.31])  # the hip right above the top's far edge
    # 5 cm past the edge, on the level below: within flat_radius (6 cm) of the edge, not level.
    assert not selector.level(np.array([2.30, 0.0]))
    # 7 cm past it: level ground, but from this hip the shin would touch the edge ...
    foot = np.array([2.32, 0.0, 2 * 0.08 + 0.0265])
    assert selector.level(foot[:2])
    assert not selector.leg_clear(foot, hip, 0.0)
    # ... while from a hip 10 cm ahead of the foot (the shin leaning away from the edge) it is clear.
    assert selector.leg_clear(foot, foot + np.array([0.1, 0.0, 0.31]), 0.0)
    # The knee of the two-link leg is behind the foot, as on the robot.
    knee = selector.knee(np.array([0.24, -0.134, 0.026]), np.array([0.24, -0.134, 0.337]), 0.0)
    np.testing.assert_allclose(knee, [0.044, -0.134, 0.1815], atol=1e-3)  # Aliengo's nominal posture (MuJoCo)
    chosen = selector.select("RR", 5.0, np.array([2.32, 0.0]), 0.0, foot_height=0.0265, hip=hip)
    chosen_foot = np.array([*chosen, height(*chosen) + 0.0265])
    assert selector.valid(chosen_foot, hip, 0.0)
    assert not 2.25 - 0.06 < chosen[0] < 2.25 + 0.06  # never on the edge


def test_a_swing_target_does_not_flip_across_an_edge():
    selector, height = _pyramid_selector()
    hip = np.array([1.0, 0.0, 0.45])
    # The nominal point slides across the band in front of the riser at x = 1.05 during a swing.
    choices = [selector.select("FR", 3.25, np.array([x, 0.0]), 0.0, foot_height=0.0265, hip=hip, latch=True)
               for x in np.linspace(1.0, 1.12, 13)]
    levels = {round(height(*c), 3) for c in choices}
    assert len(levels) == 1  # one step level for the whole swing


def test_swing_over_a_riser_clears_it():
    from layered_locomotion.config.scenario import PyramidStairsTerrain

    terrain = PyramidStairsTerrain(rise=0.1, go=0.6, levels=2, top_size=0.6, center=(1.30, 0.0))  # riser at 0.40
    robot = FloatingMassRobot(mass=20.0, contacts=[ContactSpec(name=n, corners=[(0, 0, 0)]) for n in HIPS])
    context = BuildContext(robot=robot, scenario=ScenarioConfig(terrain=terrain), base_dt=0.001, period_ticks=10,
                           rng=np.random.default_rng(0))
    planner = GaitPlannerConfig(forward_speed=0.3, start_time=0.0).build(context)
    state = quadruped_state(velocity=(0.3, 0.0, 0.0))  # as commanded: no capture-point term
    state = state.__class__(**{**state.__dict__, "contact_positions": {
        n: np.array([x + 0.1, y, 0.02]) for n, (x, y) in HIPS.items()}})  # FL/FR 6 cm before the riser
    planner.reset(initial_state=state)
    plan = planner.step(state, tick=310, time=0.31)  # FL swinging (lifted at 0.3)
    swing = plan.swing_trajectories["FL"]
    landing = plan.contact_plan.current_or_next_phase("FL", 0.31)
    assert landing.position[2] == pytest.approx(0.1 + 0.02)  # on the step, at the foot's height above it
    assert landing.position[0] >= 0.40 + 0.06  # off the edge (the nominal point is 4 cm past it)
    for t in np.linspace(swing.start_time, swing.end_time, 201):
        p = swing(t).position
        assert p[2] >= height_under(terrain, p) + 0.02 - 1e-9  # the foot never goes into the step


def height_under(terrain, point) -> float:
    from layered_locomotion.terrain import TerrainHeight, terrain_boxes

    return TerrainHeight(terrain_boxes(terrain, np.random.default_rng(0)))(point[0], point[1])


def test_base_pitch_follows_the_ground_between_front_and_rear_feet():
    from layered_locomotion.config.scenario import PyramidStairsTerrain

    # Front feet (x = 0.24) on a 10 cm step from x = 0.2, hind feet (x = -0.24) on the floor.
    terrain = PyramidStairsTerrain(rise=0.1, go=0.5, levels=1, top_size=1.0, center=(0.7, 0.0))
    robot = FloatingMassRobot(mass=20.0, contacts=[ContactSpec(name=n, corners=[(0, 0, 0)]) for n in HIPS])
    context = BuildContext(robot=robot, scenario=ScenarioConfig(terrain=terrain), base_dt=0.001, period_ticks=10,
                           rng=np.random.default_rng(0))
    feet = {n: np.array([x, y, 0.1 + 0.02 if x > 0 else 0.02]) for n, (x, y) in HIPS.items()}
    state = quadruped_state()
    state = state.__class__(**{**state.__dict__, "contact_positions": feet})
    for gain, expected in ((1.0, -math.atan2(0.1, 0.48)), (0.5, -0.5 * math.atan2(0.1, 0.48)), (0.0, 0.0)):
        planner = GaitPlannerConfig(forward_speed=0.0, start_time=5.0, pitch_gain=gain).build(context)
        planner.reset(initial_state=state)
        for tick in range(0, 2001, 20):  # standing: the feet stay where they are
            plan = planner.step(state, tick=tick, time=tick / 1000)
        assert plan.com_trajectory.pitch_at(2.0) == pytest.approx(expected, abs=1e-4)  # nose up: front higher


def test_stance_before_the_gait_starts_is_listed_in_any_window():
    gait = PeriodicGait(offsets=TROT_OFFSETS, frequency=2.0, duty_factor=0.6, start_time=5.0)
    # A window that ends before the start: every foot stands through it, until its first lift-off.
    assert gait.stance_intervals("FL", 0.0, 1.0) == [(-math.inf, pytest.approx(5.3))]
    assert gait.stance_intervals("FR", 0.0, 1.0) == [(-math.inf, pytest.approx(5.05))]
    np.testing.assert_allclose(gait.stance_intervals("FL", 4.0, 6.0), [(-math.inf, 5.3), (5.5, 5.8), (6.0, 6.3)])


def test_a_swing_shape_is_kept_while_its_landing_point_stays_within_the_tolerance():
    from layered_locomotion.config.scenario import PyramidStairsTerrain
    from layered_locomotion.messages import ContactPhase

    robot = FloatingMassRobot(mass=20.0, contacts=[ContactSpec(name=n, corners=[(0, 0, 0)]) for n in HIPS])
    scenario = ScenarioConfig(terrain=PyramidStairsTerrain(rise=0.08, go=0.6, levels=2, top_size=0.6, center=(1.5, 0.0)))
    context = BuildContext(robot=robot, scenario=scenario, base_dt=0.001, period_ticks=10, rng=np.random.default_rng(0))
    planner = GaitPlannerConfig(forward_speed=0.3).build(context)
    planner.reset(initial_state=quadruped_state())
    assert planner.footholds.enabled and planner.config.footholds.reuse_tolerance == pytest.approx(0.005)
    lift = np.array([0.55, 0.13, 0.0])  # lifting before the riser at x = 0.6, landing on the step

    def landing(x):
        return ContactPhase(1.2, 1.5, np.array([x, 0.13, 0.08]), np.eye(3))

    first = planner._swing_to("FL", 1.0, lift, landing(0.75))
    shape = planner._swing_shapes["FL"]
    assert first.top > 0.08 + 0.05 - 1e-9  # over the step by the apex
    near = planner._swing_to("FL", 1.0, lift, landing(0.753))
    assert planner._swing_shapes["FL"] is shape  # kept: the same shape, to the new end point
    np.testing.assert_allclose(near.sample(1.2).position, [0.753, 0.13, 0.08])
    assert near.top == first.top
    planner._swing_to("FL", 1.0, lift, landing(0.77))
    assert planner._swing_shapes["FL"] is not shape  # moved 2 cm: found again
    again = planner._swing_shapes["FL"]
    planner._swing_to("FL", 1.05, lift, landing(0.77))
    assert planner._swing_shapes["FL"] is not again  # another lift-off: another swing
