"""The whole chain on a standing robot: stand planner -> the real nominal
centroidal MPC (IPOPT) -> whole-body QP -> MuJoCo, with a push to react to."""

from __future__ import annotations

import numpy as np
import pytest

from layered_locomotion.config.stack import config_from_dict
from layered_locomotion.scheduler.loop import build_stack
from layered_locomotion.testing.stacks import standing_stack_dict

pytestmark = pytest.mark.usefixtures("repo_cwd")

FEET = ("FL", "FR", "RL", "RR")
PUSH_N = 40.0  # [N] sideways on the trunk for 0.1 s from t = 0.3 s


@pytest.fixture(scope="module")
def standing_run():
    data = standing_stack_dict("aliengo", pushes=[{"force": [0.0, PUSH_N, 0.0], "start_s": 0.3, "duration_s": 0.1}])
    data["mpc"] = {"kind": "nominal", "horizon_knots": 10, "knot_dt": 0.05}  # solver: the configured default
    return build_stack(config_from_dict(data)).run()


def test_the_robot_stands_through_a_push(standing_run):
    result = standing_run
    assert result.success and not result.fell, result.error
    assert result.call_counts["mpc"] == 50 and result.call_counts["wbc"] == 200
    assert all(count == 0 for count in result.fallbacks.values())
    assert result.mpc_solves["success"].all()
    com, reference = result.log["com"], result.log["com_reference"]
    rows = np.isfinite(reference[:, 2])
    height_error = np.abs(com[rows, 2] - reference[rows, 2])
    assert height_error.mean() < 3e-3 and height_error.max() < 5e-3  # 0.8 / 1.1 mm measured
    sideways = com[:, 1] - com[0, 1]
    assert 5e-3 < sideways.max() < 0.03  # the push moved it (12.5 mm measured), not far
    assert sideways[-1] < sideways.max() - 1e-3 and result.log["com_velocity"][-1, 1] < 0.0  # on its way back


def test_the_feet_carry_the_mpc_forces(standing_run):
    # The MPC's normal force on each foot (the knot in effect) is what MuJoCo measures under it.
    log = standing_run.log
    weight = 9.81 * 24.638
    for name in FEET:
        desired, measured = log[f"force_desired/{name}"][:, 2], log[f"force/{name}"][:, 2]
        rows = np.isfinite(desired)
        assert rows.sum() > 900
        assert desired[rows].mean() == pytest.approx(weight / 4, rel=0.05)
        assert np.abs(measured[rows] - desired[rows]).mean() < 0.05 * weight  # ~6 N of 242 N measured
