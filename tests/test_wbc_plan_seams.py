"""What the whole-body controller reads from a plan is declared on the
messages: the CoM trajectory's heading, yaw rate and pitch (with defaults),
and typed swing trajectories."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from layered_locomotion.exceptions import InfeasibleRequestError
from layered_locomotion.messages import CentroidalReference, ComTrajectory, FootTrajectory, PlannerOutput, SwingSample
from layered_locomotion.planning.stand_planner import ConstantCom
from layered_locomotion.planning.swing import SwingTrajectory
from layered_locomotion.testing.fakes import standing_plan


class _Turning(ComTrajectory):
    """A heading turning at 0.3 rad/s, no closed-form yaw rate."""

    def sample(self, times):
        times = np.atleast_1d(times)
        zeros = np.zeros((len(times), 3))
        return CentroidalReference(times, zeros, zeros, zeros, zeros)

    def heading_at(self, time):
        return 0.1 + 0.3 * time


def test_a_trajectory_without_heading_plans_none_level_and_still():
    trajectory = ConstantCom(np.array([0.0, 0.0, 0.4]))
    assert trajectory.heading_at(1.0) is None  # the controller holds its initial heading
    assert trajectory.yaw_rate_at(1.0) == 0.0
    assert trajectory.pitch_at(1.0) == 0.0


def test_the_default_yaw_rate_differentiates_the_heading():
    trajectory = _Turning()
    assert trajectory.yaw_rate_at(2.0) == pytest.approx(0.3, rel=1e-9)
    assert trajectory.pitch_at(2.0) == 0.0


def test_plans_hold_only_typed_trajectories():
    plan = standing_plan()
    assert dict(plan.swing_trajectories) == {}  # none planned
    with pytest.raises(TypeError):
        plan.swing_trajectories["left_foot"] = None  # read-only
    swing = SwingTrajectory(start_time=0.0, end_time=0.2, start=np.zeros(3), end=np.array([0.1, 0.0, 0.0]), apex=0.05)
    typed = PlannerOutput(
        tick=0, contact_plan=plan.contact_plan, com_trajectory=plan.com_trajectory, swing_trajectories={"left_foot": swing}
    )
    assert isinstance(typed.swing_trajectories["left_foot"], FootTrajectory)
    sample = typed.swing_trajectories["left_foot"].sample(0.1)
    assert isinstance(sample, SwingSample) and sample.position[2] == pytest.approx(0.05)
    assert pickle.loads(pickle.dumps(typed)).swing_trajectories["left_foot"].sample(0.1).position[2] == pytest.approx(0.05)
    with pytest.raises(InfeasibleRequestError, match="'left_foot'.*not a FootTrajectory"):
        PlannerOutput(
            tick=0,
            contact_plan=plan.contact_plan,
            com_trajectory=plan.com_trajectory,
            swing_trajectories={"left_foot": lambda t: (np.zeros(3),) * 3},
        )
    with pytest.raises(InfeasibleRequestError, match="not a ComTrajectory"):
        PlannerOutput(tick=0, contact_plan=plan.contact_plan, com_trajectory=object())
