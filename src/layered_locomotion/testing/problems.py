"""Standard MPC problems for tests: the reduced model in the first single
support of the Fig. 1 walk, with a slightly perturbed measured state."""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import FloatingMassRobot
from layered_locomotion.config.scenario import ScenarioConfig
from layered_locomotion.messages import CentroidalState, PlannerOutput, RobotState
from layered_locomotion.planning.footstep_planner import FootstepPlanner
from layered_locomotion.planning.footstep_planner_config import FootstepPlannerConfig
from layered_locomotion.sim.centroidal import CentroidalSimulator
from layered_locomotion.sim.centroidal_config import CentroidalSimConfig

REDUCED_ROBOT = FloatingMassRobot()
"""The Fig. 1 floating mass (56.7 kg, two 0.2 x 0.1 m feet, μ = 0.33)."""


class MpcProblem(NamedTuple):
    plan: PlannerOutput
    state: RobotState
    time: float  # [s]


def reduced_context(period_ticks: int = 100) -> BuildContext:
    """Build context of a layer of the reduced model (base tick 1 ms)."""
    return BuildContext(robot=REDUCED_ROBOT, scenario=ScenarioConfig(), base_dt=0.001,
                        period_ticks=period_ticks, rng=np.random.default_rng(0))


def fig1_single_support() -> MpcProblem:
    """At t = 1.2 s the left foot is in the air; the CoM is 2-3 cm off its
    reference and moving."""
    plan = FootstepPlanner(FootstepPlannerConfig(), reduced_context()).initial_plan()
    state = CentroidalSimulator(CentroidalSimConfig(), reduced_context(1)).reset(plan=plan)
    time = 1.2
    centroidal = CentroidalState(
        com_position=np.array([0.02, -0.03, 0.535]),
        linear_momentum=REDUCED_ROBOT.mass * np.array([0.05, -0.1, 0.02]),
        angular_momentum=REDUCED_ROBOT.mass * np.array([0.01, -0.02, 0.0]),
    )
    state = replace(state, tick=1200, time=time, centroidal=centroidal,
                    contacts_active={"left_foot": False, "right_foot": True})
    return MpcProblem(plan, state, time)


def build_reduced_mpc(kind: str, *, horizon_knots: int, knot_dt: float = 0.1, **options):
    """An installed MPC plugin of ``kind`` built for the reduced model, MPC at 10 Hz."""
    from layered_locomotion.registry import config_class

    config = config_class("mpc", kind)(kind=kind, horizon_knots=horizon_knots, knot_dt=knot_dt, **options)
    return config.build(reduced_context())
