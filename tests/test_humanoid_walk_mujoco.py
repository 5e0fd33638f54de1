"""A short G1 walk in MuJoCo (configs/g1_walk.yaml, 3 s): it stays up and
makes its steps where they were planned."""

from __future__ import annotations

import numpy as np
import pytest

from layered_locomotion.testing.models import robot_available
from layered_locomotion.testing.stacks import run_short_walk

pytestmark = [
    pytest.mark.usefixtures("repo_cwd"),
    pytest.mark.skipif(not robot_available("g1"), reason="g1 model absent"),
]


def test_three_second_g1_walk_stays_up_and_completes_its_steps():
    stack, result = run_short_walk("configs/g1_walk.yaml")
    assert result.success and not result.fell, result.error
    assert result.fallbacks["wbc"] == 0
    log, steps = result.log, stack.planner.pattern.steps
    assert len(steps) == 3 and steps[-1].touchdown_time < 2.9
    time = log["time"]
    for step in steps:
        after = np.searchsorted(time, step.touchdown_time + 0.1)
        assert log[f"active/{step.contact}"][after]  # on the ground ...
        landed = log[f"contact/{step.contact}"][after]
        assert np.linalg.norm(landed[:2] - step.end[:2]) < 0.03  # ... where it was planned
    walking = result.summary()["walking"]
    assert walking["steps_completed"] == 3
    assert walking["foothold_error_max_m"] < 0.03
    assert 0.0 < walking["angular_momentum_per_mass_max"] < 0.3
    assert 0.0 < walking["com_error_max_m"] < 0.05
    # the CoM went forward with the feet, and stayed at its height
    assert log["com"][-1, 0] - log["com"][0, 0] > 0.5 * stack.config.planner.step_length * 2
    assert np.max(np.abs(log["com"][:, 2] - log["com"][0, 2])) < 0.03
