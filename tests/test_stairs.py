"""Stairs: the Table I pyramid on the commanded path, the crossing and fall
records, swing paths that clear steps, and Aliengo over a 12 cm pyramid."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from layered_locomotion.experiments import table1
from layered_locomotion.experiments.table1 import grid
from layered_locomotion.planning.swing import (
    SwingTrajectory,
    swing_clearance,
    swing_path,
)

REPO = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------- placement on the path


def _bottom_half(terrain) -> float:
    return terrain["top_size"] / 2 + (terrain["levels"] - 1) * terrain["go"]


def test_straight_path_puts_the_first_riser_ahead_and_lasts_until_crossed():
    sample = table1.TrialSample(forward_speed=0.2, yaw_rate=0.0, rise=0.07, go=0.5)
    placement = table1.pyramid_stairs(sample, duration_s=5.0, start_time_s=0.5)
    terrain = placement.terrain
    half = _bottom_half(terrain)
    assert terrain["levels"] == table1.MIN_LEVELS and placement.yaw_rate == 0.0
    assert terrain["center"][1] == pytest.approx(0.0)
    assert terrain["center"][0] - half == pytest.approx(table1.FIRST_RISER_X, abs=grid.PATH_STEP)
    # Exit: the CoM CROSS_MARGIN past the far riser, reached before the trial ends.
    far = terrain["center"][0] + half
    assert placement.exit_distance == pytest.approx(far + table1.CROSS_MARGIN, abs=grid.PATH_STEP)
    walked = sample.forward_speed * (placement.duration_s - 0.5)
    assert walked >= placement.exit_distance + sample.forward_speed * grid.CROSS_TIME_MARGIN_S - 1e-9
    assert placement.duration_s > 5.0 and placement.duration_s % grid.DURATION_STEP_S == 0.0
    # A long campaign duration gets more levels, still crossed within it.
    long = table1.pyramid_stairs(sample, duration_s=40.0, start_time_s=0.5)
    assert long.terrain["levels"] == table1.MAX_LEVELS and long.duration_s == 40.0
    assert 0.5 + long.exit_distance / sample.forward_speed + grid.CROSS_TIME_MARGIN_S <= 40.0


@pytest.mark.parametrize("seed", range(12))
def test_pyramid_lies_on_the_commanded_arc(seed):
    sample = table1.sample_trial(seed)
    placement = table1.pyramid_stairs(sample, duration_s=10.0, start_time_s=0.5)
    terrain, centre = placement.terrain, np.array(placement.terrain["center"])
    half = _bottom_half(terrain)
    s = np.arange(0.0, placement.exit_distance + 1e-9, 0.005)
    path = table1.commanded_path(sample.forward_speed, placement.yaw_rate, s)
    chebyshev = np.max(np.abs(path - centre), axis=1)
    assert chebyshev.min() < 0.01  # the path goes through the top's centre
    assert np.all(chebyshev[s <= table1.FIRST_RISER_X] >= half - 0.01)  # starts off the pyramid
    assert chebyshev[-1] >= half + table1.CROSS_MARGIN - 0.01  # the exit is beyond the bottom level
    if placement.yaw_rate != sample.yaw_rate:
        assert abs(placement.yaw_rate) < abs(sample.yaw_rate) and placement.yaw_rate * sample.yaw_rate >= 0


def test_a_too_tight_turn_is_limited_and_the_draw_recorded():
    tight = table1.TrialSample(forward_speed=0.1, yaw_rate=0.2, rise=0.07, go=0.9)  # a 0.5 m radius
    assert table1.crossing_on_path(0.1, 0.2, 0.3 + 0.9) is None
    placement = table1.pyramid_stairs(tight, duration_s=10.0, start_time_s=0.5)
    assert 0.0 <= placement.yaw_rate < 0.2
    assert table1.crossing_on_path(0.1, placement.yaw_rate, _bottom_half(placement.terrain)) is not None


def test_trial_overrides_carry_the_placement(base_config):
    from layered_locomotion.config.stack import read_yaml

    settings = table1.CampaignSettings(read_yaml(base_config), str(base_config), 10.0, 0)
    spec = table1.make_specs(trials=1, seed=0, payloads=[0], terrains=["stairs"], variants=["nominal"])[0]
    config, _, sampled = table1.trial_config(table1.TrialJob(spec, settings))
    placement = table1.pyramid_stairs(table1.sample_trial(spec.seed), duration_s=10.0, start_time_s=0.5)
    assert config.schedule.duration_s == placement.duration_s == sampled["duration_s"]
    assert config.planner.yaw_rate == placement.yaw_rate == sampled["command"]["yaw_rate"]
    assert list(config.scenario.terrain.center) == placement.terrain["center"]
    assert sampled["terrain_params"]["exit_distance"] == placement.exit_distance


@pytest.fixture
def base_config() -> Path:
    return REPO / "configs" / "aliengo_table1.yaml"


# ------------------------------------------------------------- crossing and fall records


def _pyramid_config(base_config: Path, terrain: dict):
    from layered_locomotion.config.stack import (
        apply_overrides,
        config_from_dict,
        read_yaml,
    )

    data = apply_overrides(read_yaml(base_config), [f"scenario.terrain={json.dumps(terrain)}"])
    return config_from_dict(data, source="test")


PYRAMID = {"kind": "pyramid_stairs", "rise": 0.1, "go": 0.5, "levels": 2, "top_size": 0.6, "center": [1.25, 0.0]}


def _walk_log(xs: np.ndarray) -> dict[str, np.ndarray]:
    """A log of a robot walking along x (feet 0.24 m ahead and behind, 0.13 m aside)."""
    com = np.column_stack([xs, np.zeros_like(xs), np.full_like(xs, 0.4)])
    log = {"com": com}
    for name, (dx, dy) in {"FL": (0.24, 0.13), "FR": (0.24, -0.13), "RL": (-0.24, 0.13), "RR": (-0.24, -0.13)}.items():
        log[f"contact/{name}"] = com + [dx, dy, -0.38]
    return log


def test_crossed_needs_the_top_and_every_foot_down_beyond(base_config):
    config = _pyramid_config(base_config, PYRAMID)  # x from 0.45 (first riser) to 2.05 (far riser)
    assert table1.crossed_pyramid(config, _walk_log(np.linspace(0.0, 2.5, 300))) is True
    assert table1.crossed_pyramid(config, _walk_log(np.linspace(0.0, 1.1, 300))) is False  # climbed only
    assert table1.crossed_pyramid(config, _walk_log(np.linspace(0.0, 2.2, 300))) is False  # hind feet still up
    there_and_back = np.concatenate([np.linspace(0.0, 0.9, 100), np.linspace(0.9, 0.0, 100)])
    assert table1.crossed_pyramid(config, _walk_log(there_and_back)) is False  # never over the top
    flat = _pyramid_config(base_config, {"kind": "flat"})
    assert table1.crossed_pyramid(flat, _walk_log(np.linspace(0.0, 2.5, 10))) is None


def test_crossed_share_in_results_and_table():
    records = []
    for trial, crossed in enumerate([True, True, False]):
        records.append({"payload_kg": 0.0, "terrain": "stairs", "variant": "stable", "trial": trial,
                        "success": True, "com_z_error": 0.01, "crossed": crossed})
    records.append({"payload_kg": 0.0, "terrain": "flat", "variant": "stable", "trial": 0, "success": True,
                    "com_z_error": 0.01, "crossed": None})
    cells = table1.aggregate(records, payloads=[0.0], terrains=["flat", "stairs"], variants=["stable"])
    flat, stairs = cells
    assert flat["crossings"] is None and flat["crossed_rate"] is None
    assert stairs["crossings"] == 2 and stairs["crossed_rate"] == pytest.approx(2 / 3)
    assert table1.crossed_share(cells) == (2, 3)
    text = table1.format_table1(cells, variants=["stable"])
    assert "crossed" in text and "2/3 (67 %)" in text


def test_fall_cause_names_the_contact_pair():
    """Aliengo dropped upside down beside a pyramid, no torques: the first
    contact of a body other than a foot ends it, and is named."""
    pytest.importorskip("mujoco")
    from layered_locomotion.messages import WbcCommand

    terrain = {**PYRAMID, "center": [0.0, 0.0], "rise": 0.05}
    _, stack = _aliengo_stack([f"scenario.terrain={json.dumps(terrain)}", "scenario.payload=null",
                               "sim.initial_base_rpy=[3.14159,0.0,0.0]", "sim.initial_base_position=[0.0,0.0,0.6]",
                               "sim.fall_height_fraction=0.0"])
    sim = stack.sim
    state = sim.reset(plan=None)
    assert not state.fallen and state.fall_cause is None
    names = [sim.model.geom(g).name for g in range(sim.model.ngeom) if sim.model.geom(g).name.startswith("step ")]
    assert names == ["step 1", "step 2"]
    tick = 0
    while not state.fallen and tick < 2000:
        state = sim.step(WbcCommand(tick=tick), tick=tick, time=tick * 1e-3)
        tick += 1
    cause = state.fall_cause
    assert state.fallen and cause is not None and cause.kind == "contact"
    robot_body, ground = cause.bodies
    assert ground == "step 2" and robot_body not in ("world", "terrain")  # the top step is under the trunk
    assert cause.time == pytest.approx(state.time) and cause.time > 0.0
    record = table1.fall_cause_record(cause)
    assert record == {"time": cause.time, "kind": "contact", "bodies": [robot_body, ground]}


# ------------------------------------------------------------- swing clearance


def _step_ground(edge: float, rise: float):
    """A step at x = ``edge`` of height ``rise`` (vectorised)."""
    return lambda x, y: np.where(np.asarray(x) >= edge, rise, 0.0)


def test_swing_clearance_finds_a_path_into_the_riser():
    start, end = np.array([0.0, 0.0, 0.02]), np.array([0.3, 0.0, 0.14])  # onto a 12 cm step at x = 0.02
    ground = _step_ground(0.02, 0.12)
    plain = SwingTrajectory(start_time=0.0, end_time=0.2, start=start, end=end, apex=0.05, obstacle_height=0.14)
    assert swing_clearance(plain, ground) < 0.0  # moves forward before it is up: the toe hits the riser
    shaped = SwingTrajectory(start_time=0.0, end_time=0.2, start=start, end=end, apex=0.05, obstacle_height=0.14,
                             rise_fraction=0.4, fall_fraction=0.45, move_start=0.3, move_end=0.75)
    assert swing_clearance(shaped, ground) > 0.015  # up before it moves over the edge
    times, points = swing_path(shaped)
    assert times[0] > 0.0 and times[-1] < 0.2 and points.shape == (len(times), 3)


def _aliengo_stack(overrides):
    from layered_locomotion.config.stack import (
        apply_overrides,
        config_from_dict,
        read_yaml,
    )
    from layered_locomotion.scheduler import build_stack

    data = apply_overrides(read_yaml(REPO / "configs" / "aliengo_table1.yaml"), overrides)
    config = config_from_dict(data, source="test")
    return config, build_stack(config)


def test_planner_reshapes_a_swing_that_would_hit_a_riser():
    """A front foot lifting 2 cm before a 12 cm riser: the planner's swing
    rises before it moves, and its whole path stays above the step."""
    from layered_locomotion.messages import ContactPhase
    from layered_locomotion.planning.footholds import GroundHeights
    from layered_locomotion.terrain import TerrainHeight, terrain_boxes

    terrain = {**PYRAMID, "rise": 0.12}
    config, stack = _aliengo_stack([f"scenario.terrain={json.dumps(terrain)}", "scenario.payload=null",
                                    "planner.forward_speed=0.3"])
    planner = stack.planner
    state = stack.sim.reset(plan=None)
    planner.reset(initial_state=state)
    ground = GroundHeights(TerrainHeight(terrain_boxes(config.scenario.terrain, np.random.default_rng(0))))
    name = next(n for n in planner.corners if planner._hips[n][0] > 0)  # a front foot
    foot = np.array(state.contact_positions[name], float)
    radius = planner._clearance[name]
    lift = np.array([0.45 - 0.02, foot[1], radius])
    land = ContactPhase(0.2, 0.5, np.array([0.45 + 0.2, foot[1], 0.12 + radius]), np.eye(3))
    plain = SwingTrajectory(start_time=0.0, end_time=0.2, start=lift, end=land.position, apex=0.05,
                            obstacle_height=0.12 + radius)
    assert swing_clearance(plain, ground) < radius  # the plain swing scrapes into the riser
    cleared = planner._clear_swing(name, plain)
    assert swing_clearance(cleared, ground) >= radius  # the foot's contact point stays above the step
    assert np.allclose(cleared.sample(0.0).position, lift) and np.allclose(cleared.sample(0.2).position, land.position)


def test_aliengo_crosses_a_12cm_pyramid():
    """The default stack (configs/aliengo_table1.yaml: stable MPC, 10 kg
    payload, the default planner) walks up a 2-level pyramid of 12 cm rises
    and back down beyond it without falling (10.5 s simulated: Table I's
    duration rule for 0.3 m/s; about 10 s on an idle core)."""
    terrain = {**PYRAMID, "rise": 0.12}  # first riser at x = 0.45, far riser at x = 2.05
    exit_distance = 2.05 + table1.CROSS_MARGIN
    duration = math.ceil((0.5 + exit_distance / 0.3 + grid.CROSS_TIME_MARGIN_S) / grid.DURATION_STEP_S) * grid.DURATION_STEP_S
    assert duration == 10.5
    config, stack = _aliengo_stack([f"scenario.terrain={json.dumps(terrain)}", f"schedule.duration_s={duration}",
                                    "planner.forward_speed=0.3"])
    result = stack.run()
    assert result.success, result.fall_cause
    assert table1.crossed_pyramid(config, result.log) is True


def test_a_step_down_swing_falls_slowly():
    """Stepping 12 cm down, the planner's swing rises by the apex quickly and
    comes down over most of the swing: its fastest descent is slower than
    the fixed step shape's, and its path still clears the step's edge."""
    from layered_locomotion.planning.footholds import GroundHeights
    from layered_locomotion.terrain import TerrainHeight, terrain_boxes

    terrain = {**PYRAMID, "rise": 0.12}
    config, stack = _aliengo_stack([f"scenario.terrain={json.dumps(terrain)}", "scenario.payload=null"])
    planner = stack.planner
    state = stack.sim.reset(plan=None)
    planner.reset(initial_state=state)
    ground = GroundHeights(TerrainHeight(terrain_boxes(config.scenario.terrain, np.random.default_rng(0))))
    name = next(n for n in planner.corners if planner._hips[n][0] < 0)  # a hind foot
    radius = planner._clearance[name]
    far = 2.05  # the far riser of the lower step; the top platform ends at 1.55
    lift = np.array([1.55 - 0.08, 0.1, 0.24 + radius])
    land = np.array([1.55 + 0.1, 0.1, 0.12 + radius])
    assert far > land[0]
    fixed = SwingTrajectory(start_time=0.0, end_time=0.2, start=lift, end=land, apex=0.05,
                            obstacle_height=0.24 + radius, **planner.config.step_swing.model_dump())
    cleared = planner._clear_swing(name, fixed)
    shape = planner._level_change_shape(fixed)
    assert shape["rise_fraction"] < shape["fall_fraction"]
    budget = planner.config.step_swing.rise_fraction + planner.config.step_swing.fall_fraction
    assert shape["rise_fraction"] + shape["fall_fraction"] == pytest.approx(budget)

    def fastest_descent(swing):
        return -min(swing.sample(t).velocity[2] for t in np.linspace(0.0, 0.2, 201))

    assert fastest_descent(cleared) < 0.7 * fastest_descent(fixed)
    assert swing_clearance(cleared, ground) >= radius - 1e-6
