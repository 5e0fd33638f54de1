"""The gait planner's caches and shortcuts give what computing afresh gives,
bit for bit: per-heading values (a new heading, a new command, new hips at a
reset), foothold decisions kept per placement, the one-level shortcuts of the
swing and path tests on stairs, the float paths of the reference and of a
swing's path, the swing solves and numpy values kept per exact input, and the
phases the planner builds itself."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import ContactSpec, FloatingMassRobot
from layered_locomotion.config.scenario import ScenarioConfig
from layered_locomotion.messages import CentroidalState, ContactPhase, RobotState
from layered_locomotion.planning import footholds as footholds_module
from layered_locomotion.planning import swing as swing_module
from layered_locomotion.planning import velocity_reference as reference_module
from layered_locomotion.planning.footholds import FootholdSelector
from layered_locomotion.planning.gait import TROT_OFFSETS, PeriodicGait
from layered_locomotion.planning.gait_planner import mean, planned_phase
from layered_locomotion.planning.gait_planner_config import GaitPlannerConfig
from layered_locomotion.planning.swing import SwingTrajectory, swing_path
from layered_locomotion.planning.velocity_reference import (
    HeightProfile,
    VelocityCommandTrajectory,
    numpy_cos_sin,
    numpy_exp,
)

HIPS = {"FL": (0.24, 0.13), "FR": (0.24, -0.13), "RL": (-0.24, 0.13), "RR": (-0.24, -0.13)}
STAIRS = {"kind": "pyramid_stairs", "rise": 0.08, "go": 0.3, "levels": 2, "top_size": 0.6, "center": (0.9, 0.0)}
RADIUS = 0.02  # the feet's height above the ground when standing


def build_planner(*, terrain: dict | None = None, **options):
    robot = FloatingMassRobot(mass=20.0, contacts=[ContactSpec(name=n, corners=[(0, 0, 0)]) for n in HIPS])
    scenario = ScenarioConfig(terrain=terrain) if terrain is not None else ScenarioConfig()
    context = BuildContext(robot=robot, scenario=scenario, base_dt=0.001, period_ticks=20, rng=np.random.default_rng(0))
    return GaitPlannerConfig(**options).build(context)


def state_at(time: float, com: np.ndarray, velocity: np.ndarray, *, spread: float = 1.0, ground=None) -> RobotState:
    feet = {}
    for name, (x, y) in HIPS.items():
        fx, fy = com[0] + spread * x, com[1] + spread * y
        feet[name] = np.array([fx, fy, (0.0 if ground is None else ground(fx, fy)) + RADIUS])
    return RobotState(
        tick=round(time * 1000), time=time, mass=20.0,
        centroidal=CentroidalState(np.asarray(com, float), 20.0 * np.asarray(velocity, float), np.zeros(3)),
        contact_positions=feet, contact_rotations={n: np.eye(3) for n in feet},
        contacts_active={n: True for n in feet},
    )


def walk(*, speed: float, seconds: float, seed: int, ground=None, spread: float = 1.0) -> list[RobotState]:
    """Measured states of a body walking at about ``speed`` [m/s] (noisy
    position and velocity), at 50 Hz from t = 0."""
    rng = np.random.default_rng(seed)
    states, com = [], np.array([0.0, 0.0, 0.4])
    for tick in range(int(seconds * 50)):
        time = tick * 0.02
        velocity = np.array([speed if time >= 0.2 else 0.0, 0.0, 0.0]) + rng.normal(0.0, 0.03, 3)
        com = com + 0.02 * velocity * [1, 1, 0] + [0.0, 0.0, rng.normal(0.0, 0.002)]
        states.append(state_at(time, com, velocity, spread=spread, ground=ground))
    return states


def flat(output, *, samples: int = 21) -> np.ndarray:
    """Every number of a plan: phases, the CoM reference and the swings sampled over the horizon."""
    plan, values = output.contact_plan, []
    for name in sorted(plan.phases):
        for phase in plan.phases[name]:
            values.extend([phase.start_time, phase.end_time, *phase.position, *np.ravel(phase.rotation)])
    reference = output.com_trajectory
    times = reference.start_time + np.linspace(-0.05, 1.0, samples)
    sampled = reference.sample(times)
    values.extend(np.ravel(sampled.com_position))
    values.extend(np.ravel(sampled.com_velocity))
    values.extend(reference.heading_at(t) for t in times.tolist())
    values.extend(reference.pitch_at(t) for t in times.tolist())
    for name in sorted(output.swing_trajectories):
        swing = output.swing_trajectories[name]
        for time in np.linspace(swing.start_time, swing.end_time, samples).tolist():
            sample = swing.sample(time)
            values.extend([*sample.position, *sample.velocity])
    return np.array(values, float)


def same(a, b) -> bool:
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


@pytest.mark.parametrize("terrain", [None, STAIRS], ids=["flat", "stairs"])
@pytest.mark.parametrize("yaw_rate", [0.0, 0.4])
def test_per_heading_values_are_what_computing_them_again_gives(terrain, yaw_rate):
    """The turned hips, rotations, path velocity and normal kept per heading:
    a planner whose cache is emptied before every call plans the same, bit
    for bit, through the start (the command changes from rest to walking)
    and, turning, with a new heading at every call."""
    options = {"forward_speed": 0.3, "lateral_speed": 0.05, "yaw_rate": yaw_rate, "start_time": 0.2, "path_gain": 1.0}
    kept, fresh = build_planner(terrain=terrain, **options), build_planner(terrain=terrain, **options)
    states = walk(speed=0.3, seconds=2.0, seed=1)
    for planner in (kept, fresh):
        planner.reset(initial_state=states[0])
    for state in states:
        fresh._per_heading.clear()
        made = kept.step(state, tick=state.tick, time=state.time)
        again = fresh.step(state, tick=state.tick, time=state.time)
        assert same(flat(made), flat(again)), state.time
    assert len(kept._per_heading) > 0


def test_a_reset_with_other_hips_drops_the_kept_values():
    """New hips at a reset (feet further apart): the plan is a new planner's, not one from the old hips."""
    options = {"forward_speed": 0.3, "start_time": 0.2}
    reused, new = build_planner(**options), build_planner(**options)
    narrow, wide = walk(speed=0.3, seconds=1.0, seed=2), walk(speed=0.3, seconds=1.0, seed=2, spread=1.3)
    reused.reset(initial_state=narrow[0])
    for state in narrow:
        reused.step(state, tick=state.tick, time=state.time)
    reused.reset(initial_state=wide[0])
    new.reset(initial_state=wide[0])
    for state in wide:
        assert same(flat(reused.step(state, tick=state.tick, time=state.time)),
                    flat(new.step(state, tick=state.tick, time=state.time)))


def stairs_planner(**options):
    planner = build_planner(terrain=STAIRS, **options)
    planner.reset(initial_state=state_at(0.0, np.array([0.0, 0.0, 0.4]), np.zeros(3)))
    return planner


def test_on_stairs_a_reset_drops_the_kept_decisions_and_swing_shapes():
    """A planner on stairs run, reset and run again on the same states plans
    as a new one, bit for bit (its foothold decisions and swing shapes are
    not carried over), and it did keep decisions while walking."""
    ground = stairs_planner().footholds.heights.at
    states = walk(speed=0.3, seconds=3.0, seed=3, ground=ground)
    reused, new = build_planner(terrain=STAIRS, forward_speed=0.3, start_time=0.2), None
    reused.reset(initial_state=states[0])
    for state in states:
        reused.step(state, tick=state.tick, time=state.time)
    searches = reused.footholds.decisions_made
    assert 0 < searches < 8 * len(states)  # fewer searches than placements planned
    reused.reset(initial_state=states[0])
    new = build_planner(terrain=STAIRS, forward_speed=0.3, start_time=0.2)
    new.reset(initial_state=states[0])
    for state in states:
        assert same(flat(reused.step(state, tick=state.tick, time=state.time)),
                    flat(new.step(state, tick=state.tick, time=state.time)))


def test_forget_before_drops_a_placement_kept_after_a_later_one():
    """``forget_before`` skips its scan while nothing kept is old enough; a
    placement kept later but touching down earlier is still dropped in time."""
    selector = stairs_planner().footholds
    hip = np.array([0.3, 0.0, 0.4])
    selector.select("FL", 1.0, np.array([0.3, 0.0]), 0.0, foot_height=RADIUS, hip=hip, latch=True)
    selector.forget_before(0.5)
    selector.select("FL", 0.8, np.array([0.3, 0.0]), 0.0, foot_height=RADIUS, hip=hip, latch=True)
    selector.forget_before(0.9)
    assert [key[1] for key in selector._decisions] == [1_000_000]
    assert [key[1] for key in selector._levels] == [1_000_000]


def test_select_at_is_select_on_floats():
    """The float entry point decides as the array one, on a fresh selector each."""
    rng = np.random.default_rng(4)
    for _ in range(40):
        nominal = np.array([rng.uniform(0.0, 1.6), rng.uniform(-0.6, 0.6)])
        hip = np.array([nominal[0] - 0.05, nominal[1], rng.uniform(0.35, 0.5)])
        heading = rng.uniform(-0.3, 0.3)
        one, other = stairs_planner().footholds, stairs_planner().footholds
        chosen = one.select("FL", 1.0, nominal, heading, foot_height=RADIUS, hip=hip, latch=True)
        floats = other.select_at("FL", 1.0, *nominal.tolist(), heading, foot_height=RADIUS, hip=tuple(hip.tolist()),
                                 latch=True)
        assert chosen.tolist() == list(floats)


def test_path_height_over_one_level_is_the_sampled_grid():
    """The one-level shortcut of ``path_height`` gives the sampled grid's
    highest and lowest ground, over treads and across edges."""
    selector = stairs_planner().footholds
    sampled = FootholdSelector(selector.terrain, flat_radius=0.06, level_tolerance=0.01, thigh_length=0.25,
                               calf_length=0.25, leg_clearance=0.04, max_shift=0.15)
    sampled.heights.uniform_on = lambda x0, y0, x1, y1: False  # always the grid
    rng, settled = np.random.default_rng(5), 0
    for _ in range(400):
        start = np.array([rng.uniform(-0.2, 2.0), rng.uniform(-0.8, 0.8), 0.0])
        end = start + [rng.uniform(0.0, 0.25), rng.uniform(-0.05, 0.05), 0.0]
        heading, behind = rng.uniform(-0.5, 0.5), rng.choice([0.0, 0.125])
        lower = np.minimum(start[:2], end[:2]) - 0.2
        settled += selector.heights.uniform(lower, np.maximum(start[:2], end[:2]) + 0.2)
        assert selector.path_height(start, end, heading, behind=behind) == sampled.path_height(
            start, end, heading, behind=behind
        )
    assert 0 < settled < 400  # both kinds of segment were tried


def test_a_plain_swing_over_one_level_is_chosen_without_sampling_as_the_test_would():
    """Whenever ``_plain_swing_clear`` settles a swing, the sampled test of
    ``_clear_swing_options`` chooses that swing's own shape too."""
    planner = build_planner(terrain=STAIRS)
    states = walk(speed=0.3, seconds=0.1, seed=6)
    planner.reset(initial_state=states[0])
    ground = planner.footholds.heights.at
    rng, settled, refused = np.random.default_rng(7), 0, 0
    for _ in range(300):
        sx, sy = rng.uniform(-0.2, 1.8), rng.uniform(-0.6, 0.6)
        ex, ey = sx + rng.uniform(0.02, 0.3), sy + rng.uniform(-0.03, 0.03)
        start = np.array([sx, sy, ground(sx, sy) + RADIUS + rng.uniform(-0.003, 0.003)])
        landing = ContactPhase(0.3, 0.6, np.array([ex, ey, ground(ex, ey) + RADIUS]), np.eye(3))
        own = planner._plain_swing_options("FL", start, landing)
        swing = SwingTrajectory(start_time=0.1, end_time=0.3, start=start, end=landing.position, **own)
        if planner._plain_swing_clear(swing, own):
            settled += 1
            planner._plain_swing_clear = lambda swing, options: False
            assert planner._clear_swing_options("FL", swing, own) is own
            del planner._plain_swing_clear
        else:
            refused += 1
    assert settled > 0 and refused > 0


def test_mean_is_numpys():
    rng = np.random.default_rng(8)
    for count in range(1, 11):
        for _ in range(200):
            values = rng.uniform(-0.3, 0.6, count).tolist()
            assert mean(values) == float(np.mean(values))


def test_horizontal_velocity_on_floats_is_the_samples():
    rng = np.random.default_rng(9)
    height = HeightProfile.constant(0.4)
    for _ in range(300):
        reference = VelocityCommandTrajectory(
            start_time=1.0, origin=np.array([0.1, -0.2, 0.4]), heading=rng.uniform(-math.pi, math.pi),
            body_velocity=(rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)), yaw_rate=rng.choice([0.0, 0.3, -0.7]),
            height=height, path_offset=rng.uniform(-0.1, 0.1, 2) if rng.uniform() < 0.7 else None,
            path_rate=rng.choice([0.0, 1.0, 2.5]),
        )
        time = 1.0 + rng.choice([-0.1, 0.0, rng.uniform(0.0, 1.0)])
        assert list(reference.horizontal_velocity_xy(time)) == reference.sample([time]).com_velocity[0, :2].tolist()


@pytest.mark.parametrize("hips", [1, 2])
def test_the_leg_test_of_some_candidates_is_theirs_among_the_whole_chunk(hips):
    """The search tests the legs of a chunk's candidates left after the ground
    tests only; their results are those of the whole chunk's test, bit for bit."""
    selector = stairs_planner().footholds
    rng, differing_rows = np.random.default_rng(10), 0
    for _ in range(200):
        count = int(rng.integers(1, 9))
        xy = np.column_stack([rng.uniform(0.0, 1.6, count), rng.uniform(-0.5, 0.5, count)])
        ground = selector.heights(xy[:, 0], xy[:, 1])
        hip = np.array([xy[0, 0] - 0.05, xy[0, 1], ground[0] + rng.uniform(0.3, 0.48)])
        if hips == 2:
            hip = np.stack([hip, hip - [0.08, 0.0, 0.03]])
        heading = rng.uniform(-0.4, 0.4)
        whole = selector._legs_clear_at(xy, ground, foot_height=RADIUS, hip=hip, heading=heading)
        rows = np.flatnonzero(rng.uniform(size=count) < 0.6)
        some = selector._legs_clear_at(xy, ground, foot_height=RADIUS, hip=hip, heading=heading, rows=rows)
        assert some.tolist() == whole[rows].tolist()
        differing_rows += len(set(whole.tolist())) > 1
    assert differing_rows > 0  # chunks with clear and blocked legs were tried


def reference_search(selector: FootholdSelector, nominal, heading, *, foot_height, hip, level):
    """The search as its docstring states it, on ``valid_many`` chunk by chunk."""
    along = np.array([math.cos(heading), math.sin(heading)])
    across = np.array([-along[1], along[0]])
    groups = (nominal[None], nominal + selector._offsets * along, nominal + selector._side_offsets * across)

    def search(leg_hip):
        for candidates in groups:
            for begin in range(0, len(candidates), 8):
                chunk = candidates[begin : begin + 8]
                ok = selector.valid_many(chunk, foot_height=foot_height, hip=leg_hip, heading=heading)
                if level is not None:
                    ok &= np.abs(selector.heights(chunk[:, 0], chunk[:, 1]) - level) <= selector.level_tolerance
                if ok.any():
                    return chunk[np.flatnonzero(ok)[0]]
        return None

    choice = search(hip)
    if choice is None and hip is not None and np.ndim(hip) == 2:
        choice = search(hip[0])
    if choice is None:
        choice = search(None)
    return nominal if choice is None else choice


@pytest.mark.parametrize("hips", [1, 2])
def test_the_search_finds_what_testing_chunk_by_chunk_finds(hips):
    """The search (ground tests of all candidates at once, leg tests of the
    candidates left) chooses what valid_many chunk by chunk chooses, bit for
    bit, near and far from edges, with and without a latched level."""
    selector = stairs_planner().footholds
    rng, moved = np.random.default_rng(11), 0
    for trial in range(150):
        nominal = np.array([rng.uniform(0.0, 1.6), rng.uniform(-0.5, 0.5)])
        ground = selector.heights.at(*nominal.tolist())
        hip = np.array([nominal[0] - rng.uniform(-0.1, 0.15), nominal[1], ground + rng.uniform(0.3, 0.5)])
        if hips == 2:
            hip = np.stack([hip, hip - [0.08, 0.0, 0.03]])
        heading = rng.uniform(-0.4, 0.4)
        level = None if trial % 3 else ground + rng.choice([0.0, 0.08])
        decision = selector._decide(("FL", trial), nominal, heading, foot_height=RADIUS, hip=hip, level=level)
        expected = reference_search(selector, nominal, heading, foot_height=RADIUS, hip=hip, level=level)
        assert decision.choice.tolist() == expected.tolist()
        moved += not np.array_equal(expected, nominal)
    assert moved > 10  # many footholds were moved off an edge


def test_ground_heights_of_many_points_box_by_box_are_those_of_few():
    """Many points are tested box by box, a few against every box at once:
    the same heights, on treads, at edges and off the stairs."""
    heights = stairs_planner().footholds.heights
    rng = np.random.default_rng(12)
    edges = [0.9 + sign * half for sign in (-1, 1) for half in (0.3, 0.6, 0.9)]
    for shape in [(300,), (40, 16), (8, 20, 3)]:
        x, y = rng.uniform(-0.2, 2.0, shape), rng.uniform(-1.0, 1.0, shape)
        x.flat[: len(edges)] = edges  # exactly on the boxes' edges
        many = heights(x, y)
        few = np.array([heights(np.array([a]), np.array([b]))[0] for a, b in zip(x.ravel(), y.ravel())]).reshape(shape)
        assert many.tolist() == few.tolist()
        assert len(set(many.ravel().tolist())) >= 3  # several levels were hit


def empty_module_caches() -> None:
    """Empty what the planning modules keep across planners (swing solves,
    numpy values, sample times and grid fractions)."""
    swing_module._hermites.clear()
    reference_module._kept.clear()
    swing_module._inner_times.cache_clear()
    footholds_module._spaced.cache_clear()


@pytest.mark.parametrize("yaw_rate", [0.0, 0.4])
def test_a_planner_with_the_module_caches_emptied_at_every_call_plans_the_same(yaw_rate):
    """On stairs, walking and turning: the plans are the same, bit for bit,
    whether what the modules keep was kept from the previous call or
    computed afresh for this one, and the caches were used."""
    options = {"forward_speed": 0.3, "yaw_rate": yaw_rate, "start_time": 0.2, "path_gain": 1.0}
    ground = stairs_planner().footholds.heights.at
    states = walk(speed=0.3, seconds=3.0, seed=13, ground=ground)
    kept, fresh = build_planner(terrain=STAIRS, **options), build_planner(terrain=STAIRS, **options)
    for planner in (kept, fresh):
        planner.reset(initial_state=states[0])
    filled = 0
    for state in states:
        made = flat(kept.step(state, tick=state.tick, time=state.time))
        filled += bool(swing_module._hermites) and bool(reference_module._kept)
        empty_module_caches()
        assert same(made, flat(fresh.step(state, tick=state.tick, time=state.time))), state.time
    assert filled > len(states) // 2


def test_kept_swing_solves_are_what_solving_gives_and_new_inputs_are_solved():
    """A swing's vertical solve kept per exact inputs: the kept coefficients
    are the solve's, read only; other inputs (a new end height, -0.0 for 0.0
    as a speed) are solved afresh, not given a kept set; a full store is emptied."""
    swing_module._hermites.clear()
    rng = np.random.default_rng(14)
    for _ in range(100):
        inputs = (rng.uniform(0.05, 0.2), rng.uniform(0.0, 0.1), rng.choice([0.0, 0.3]), rng.uniform(0.1, 0.3), 0.0)
        kept = swing_module._hermite(*inputs)
        assert swing_module._hermite(*inputs) is kept and not kept.flags.writeable
        assert kept.tolist() == swing_module._solve_hermite(*inputs).tolist()
        moved = (*inputs[:3], inputs[3] + 0.01, inputs[4])
        assert swing_module._hermite(*moved).tolist() == swing_module._solve_hermite(*moved).tolist() != kept.tolist()
    duration, p0, v0, p1 = 0.1, 0.02, 0.0, 0.1
    falling, signed = swing_module._hermite(duration, p0, v0, p1, 0.0), swing_module._hermite(duration, p0, v0, p1, -0.0)
    assert falling is not signed
    assert [math.copysign(1.0, v) for v in signed.tolist()] == [
        math.copysign(1.0, v) for v in swing_module._solve_hermite(duration, p0, v0, p1, -0.0).tolist()
    ]
    for index in range(swing_module.HERMITES_KEPT + 5):
        swing_module._hermite(0.1, 0.0, 0.0, 0.05 + 1e-4 * index, 0.0)
    assert len(swing_module._hermites) <= swing_module.HERMITES_KEPT


def test_a_swing_path_on_floats_is_the_samples():
    """``swing_path`` of a swing (plain, step-shaped, with lift and touchdown
    speeds): the times of ``np.linspace`` inside the swing, and the positions
    ``sample`` gives there, bit for bit; ``positions_at`` also outside the swing."""
    rng = np.random.default_rng(15)
    for trial in range(200):
        start = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.0, 0.2)])
        end = start + [rng.uniform(-0.3, 0.3), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)]
        shape = {} if trial % 2 else {"rise_fraction": 0.3, "fall_fraction": 0.5, "move_start": 0.1, "move_end": 0.8}
        begin = rng.uniform(0.0, 3.0)
        swing = SwingTrajectory(
            start_time=begin, end_time=begin + rng.uniform(0.1, 0.4), start=start, end=end, apex=rng.uniform(0.0, 0.1),
            obstacle_height=rng.choice([None, 0.15]), lift_velocity=rng.choice([0.0, 0.2]),
            touchdown_velocity=rng.choice([0.0, 0.1]), **shape,
        )
        samples = int(rng.integers(1, 30))
        times, points = swing_path(swing, samples=samples)
        assert times.tolist() == np.linspace(swing.start_time, swing.end_time, samples + 2)[1:-1].tolist()
        assert points.tolist() == [swing.sample(t).position.tolist() for t in times.tolist()]
        outside = [swing.start_time - 0.05, swing.end_time, swing.end_time + 0.05]
        assert [list(p) for p in swing.positions_at(outside)] == [swing.sample(t).position.tolist() for t in outside]


def test_horizontal_on_floats_is_horizontal():
    rng = np.random.default_rng(16)
    for _ in range(300):
        reference = VelocityCommandTrajectory(
            start_time=1.0, origin=np.array([0.1, -0.2, 0.4]), heading=rng.uniform(-math.pi, math.pi),
            body_velocity=(rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)), yaw_rate=rng.choice([0.0, 0.3, -0.7]),
            height=HeightProfile.constant(0.4), path_offset=rng.uniform(-0.1, 0.1, 2) if rng.uniform() < 0.7 else None,
            path_rate=rng.choice([0.0, 1.0, 2.5]),
        )
        times = (1.0 + rng.uniform(-0.2, 1.0, int(rng.integers(1, 20)))).tolist()
        assert [list(point) for point in reference.horizontal_xy(times)] == reference.horizontal(times).tolist()
    assert reference.horizontal_xy([]) == []


def test_kept_numpy_values_are_numpys_with_the_sign_of_zero():
    reference_module._kept.clear()
    rng = np.random.default_rng(17)
    for value in [*rng.uniform(-4.0, 4.0, 50).tolist(), 0.0, -0.0, math.pi]:
        for _ in range(2):  # computed, then kept
            cos, sin = numpy_cos_sin(value)
            assert (cos, sin) == (float(np.cos(value)), float(np.sin(value)))
            assert math.copysign(1.0, sin) == math.copysign(1.0, float(np.sin(value)))
            assert numpy_exp(value) == float(np.exp(value))
    assert math.copysign(1.0, numpy_cos_sin(-0.0)[1]) == -1.0 and math.copysign(1.0, numpy_cos_sin(0.0)[1]) == 1.0
    for index in range(reference_module.KEPT_VALUES + 5):
        numpy_exp(1e-3 * index)
    assert len(reference_module._kept) <= reference_module.KEPT_VALUES


def phase_values(phase: ContactPhase) -> tuple:
    return phase.start_time, phase.end_time, phase.position.tolist(), phase.rotation.tolist()


def test_a_planned_phase_is_the_contact_phase_of_its_values():
    rotation = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    rotation.setflags(write=False)
    for position in [(0.1, -0.2, 0.03), np.array([0.4, 0.0, 0.1])]:
        made, checked = planned_phase(0.5, 0.8, position, rotation), ContactPhase(0.5, 0.8, position, rotation)
        assert phase_values(made) == phase_values(checked) and list(vars(made)) == list(vars(checked))
        assert made.position.dtype == float and made.position.shape == (3,)
        assert not made.position.flags.writeable and not made.rotation.flags.writeable
        assert made.is_active(0.6) and not made.is_active(0.8)
        assert phase_values(pickle.loads(pickle.dumps(made))) == phase_values(checked)
    source = np.array([0.4, 0.0, 0.1])
    made = planned_phase(0.5, 0.8, source, rotation)
    source[0] = 9.0  # the phase holds its own copy of the position
    assert made.position.tolist() == [0.4, 0.0, 0.1]


def test_uniform_on_floats_is_uniform():
    heights = stairs_planner().footholds.heights
    rng, levels = np.random.default_rng(18), 0
    for _ in range(500):
        lower = np.array([rng.uniform(-0.2, 2.0), rng.uniform(-1.0, 1.0)])
        upper = lower + rng.uniform(0.0, 0.3, 2)
        one = heights.uniform(lower, upper)
        assert heights.uniform_on(*lower.tolist(), *upper.tolist()) == one
        levels += one
    assert 0 < levels < 500


def test_in_stance_is_the_phase_below_the_duty_factor():
    gait = PeriodicGait(offsets=TROT_OFFSETS, frequency=2.0, duty_factor=0.6, start_time=0.5)
    rng = np.random.default_rng(19)
    times = [*rng.uniform(0.0, 20.0, 2000).tolist(), *(0.5 + 0.05 * k for k in range(200))]  # and at the phase edges
    for name in TROT_OFFSETS:
        for time in times:
            assert gait.in_stance(name, time) == (time < 0.5 or gait.phase(name, time) < 0.6)
