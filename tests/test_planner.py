"""Footstep planner and quintic CoM reference."""

from __future__ import annotations

import numpy as np
import pytest

from layered_locomotion.config.robot import FloatingMassRobot
from layered_locomotion.exceptions import ConfigError, InfeasibleRequestError
from layered_locomotion.planning.footsteps import (
    FootstepList,
    contact_plan_from_footsteps,
    load_footsteps,
    mid_support_waypoints,
)
from layered_locomotion.planning.quintic import QuinticSpline


@pytest.mark.parametrize("interior", ["stop", "smooth"])
def test_spline_is_c2_and_derivatives_match_finite_differences(interior):
    rng = np.random.default_rng(0)
    times = np.cumsum(rng.uniform(0.5, 2.0, size=6))
    points = rng.normal(size=(6, 3))
    spline = QuinticSpline(times, points, interior=interior)
    sample = spline.sample(times)
    np.testing.assert_allclose(sample.com_position, points, atol=1e-12)
    np.testing.assert_allclose(sample.com_acceleration, 0, atol=1e-9)
    if interior == "stop":
        np.testing.assert_allclose(sample.com_velocity, 0, atol=1e-9)
    # continuity across each interior waypoint
    eps = 1e-10
    left, right = spline.sample(times[1:-1] - eps), spline.sample(times[1:-1] + eps)
    for name in ("com_position", "com_velocity", "com_acceleration"):
        np.testing.assert_allclose(getattr(left, name), getattr(right, name), atol=1e-5)
    # derivatives against central differences
    probe = np.linspace(times[0] + 0.01, times[-1] - 0.01, 37)
    h = 1e-5
    plus, minus, mid = spline.sample(probe + h), spline.sample(probe - h), spline.sample(probe)
    np.testing.assert_allclose((plus.com_position - minus.com_position) / (2 * h), mid.com_velocity, atol=1e-6)
    np.testing.assert_allclose((plus.com_velocity - minus.com_velocity) / (2 * h), mid.com_acceleration, atol=1e-5)
    # constant outside the span
    outside = spline.sample([times[0] - 1, times[-1] + 1])
    np.testing.assert_allclose(outside.com_position, points[[0, -1]])
    np.testing.assert_allclose(outside.com_velocity, 0)


def test_fig1_plan_timing_and_waypoints():
    robot = FloatingMassRobot()
    plan = contact_plan_from_footsteps(load_footsteps("builtin:fig1"), robot.corners())
    assert plan.is_active("left_foot", 0.5) and not plan.is_active("left_foot", 1.5)
    assert plan.is_active("right_foot", 1.5) and not plan.is_active("right_foot", 3.5)
    assert plan.current_or_next_phase("left_foot", 1.5).position[0] == pytest.approx(0.2)
    times, points = mid_support_waypoints(plan, height=0.53)
    np.testing.assert_allclose(times[:4], [0.5, 2.5, 4.5, 6.5])
    np.testing.assert_allclose(points[1], [0.1, 0.0, 0.53])
    np.testing.assert_allclose(points[-1], [1.4, -0.36, 0.53])
    assert times[-1] == pytest.approx(28.5)


def test_footstep_errors_are_clear(tmp_path):
    with pytest.raises(ConfigError, match="unknown built-in footsteps 'nope'; available: .*fig1"):
        load_footsteps("builtin:nope")
    with pytest.raises(ConfigError, match="does not exist"):
        load_footsteps(str(tmp_path / "missing.yaml"))
    bad = tmp_path / "bad.yaml"
    bad.write_text("contacts:\n  left_foot:\n    - {position: [0, 0, 0], start: 2.0, end: 1.0}\n")
    with pytest.raises(ConfigError, match="must be after start"):
        load_footsteps(str(bad))
    steps = FootstepList.model_validate({"contacts": {"hand": [{"position": [0, 0, 0], "start": 0}]}})
    with pytest.raises(InfeasibleRequestError, match="does not have"):
        contact_plan_from_footsteps(steps, FloatingMassRobot().corners())
