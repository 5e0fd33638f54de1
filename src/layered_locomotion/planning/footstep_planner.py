"""Planner that replays a footstep list with a quintic CoM reference."""

from __future__ import annotations

from dataclasses import replace

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import robot_corners
from layered_locomotion.interfaces.planner import TrajectoryPlanner
from layered_locomotion.messages import PlannerOutput, RobotState
from layered_locomotion.planning.footstep_planner_config import FootstepPlannerConfig
from layered_locomotion.planning.footsteps import (
    contact_plan_from_footsteps,
    load_footsteps,
    mid_support_waypoints,
)
from layered_locomotion.planning.quintic import QuinticSpline


class FootstepPlanner(TrajectoryPlanner):
    """The contact plan is the footstep list; the CoM reference passes through
    the mean contact position in the middle of each multiple-support phase at
    the configured height. The plan does not depend on the measured state."""

    def __init__(self, config: FootstepPlannerConfig, context: BuildContext) -> None:
        corners = robot_corners(context.robot)
        self.contact_plan = contact_plan_from_footsteps(load_footsteps(config.footsteps), corners)
        times, points = mid_support_waypoints(
            self.contact_plan, height=config.com_height, final_hold_s=config.final_hold_s
        )
        self.waypoint_times, self.waypoints = times, points
        self.com_trajectory = QuinticSpline(times, points, interior=config.interior)
        self._output = PlannerOutput(tick=0, contact_plan=self.contact_plan, com_trajectory=self.com_trajectory)

    def initial_plan(self) -> PlannerOutput:
        return self._output

    def step(self, state: RobotState, *, tick: int, time: float) -> PlannerOutput:
        return replace(self._output, tick=tick)

