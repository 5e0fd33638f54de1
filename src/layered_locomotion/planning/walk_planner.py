"""Planner of a straight biped walk: footsteps, flat-foot swings and an LIPM CoM reference."""

from __future__ import annotations

import bisect

import numpy as np

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import robot_corners
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.interfaces.planner import TrajectoryPlanner
from layered_locomotion.messages import PlannerOutput, RobotState
from layered_locomotion.planning.gait_planner import base_heading
from layered_locomotion.planning.lipm import LipmComTrajectory
from layered_locomotion.planning.walk_metrics import walking_summary
from layered_locomotion.planning.walk_pattern import WalkPattern, straight_walk
from layered_locomotion.planning.walk_planner_config import WalkPlannerConfig


class WalkPlanner(TrajectoryPlanner):
    """See :class:`WalkPlannerConfig`. The whole walk is planned at reset from
    the measured feet, CoM and base heading: the contact plan (stance phases
    at the footsteps, feet at the heading's yaw), one swing per step
    (:class:`~layered_locomotion.planning.swing.SwingTrajectory`: C2, zero
    velocity at lift-off and touchdown, ``swing_apex`` high) and the CoM of a
    linear inverted pendulum over the ZMP path of the footsteps
    (:class:`~layered_locomotion.planning.lipm.LipmComTrajectory`), at the
    heading. Each call hands the swing of every foot that is in the air or
    lifts next."""

    def __init__(self, config: WalkPlannerConfig, context: BuildContext) -> None:
        self.config = config
        self.corners = robot_corners(context.robot)
        if len(self.corners) != 2:
            raise ConfigError(
                f"the walk planner needs a robot with two feet, got contacts {sorted(self.corners)}",
                path="planner.kind",
            )
        self.pattern: WalkPattern | None = None
        self._output: PlannerOutput | None = None

    def reset(self, *, initial_state: RobotState) -> None:
        config = self.config
        self._mass = float(initial_state.mass)
        feet = {n: np.array(initial_state.contact_positions[n], float) for n in self.corners}
        com = np.array(initial_state.centroidal.com_position, float)
        feet_height = float(np.mean([p[2] for p in feet.values()]))
        if config.com_height is not None:
            com[2] = feet_height + config.com_height
        heading = base_heading(initial_state)
        self.pattern = straight_walk(
            feet,
            heading=heading,
            step_length=config.step_length,
            steps=config.steps,
            first_swing=config.first_swing,
            start_time=config.start_time,
            swing_duration=config.swing_duration,
            double_support_s=config.double_support_s,
            shift_s=config.shift_s,
            zmp_inset=config.zmp_inset,
        )
        self.com_trajectory = LipmComTrajectory(
            zmp_times=self.pattern.zmp_times,
            zmp_points=self.pattern.zmp_points,
            initial_com=com,
            height=float(com[2]) - feet_height,
            heading=heading,
        )
        self.contact_plan = self.pattern.contact_plan(self.corners)
        self.swings = self.pattern.swings(apex=config.swing_apex)
        self._touchdowns = {
            name: [s for s, step in zip(self.swings, self.pattern.steps) if step.contact == name] for name in self.corners
        }
        self._output = PlannerOutput(tick=0, contact_plan=self.contact_plan, com_trajectory=self.com_trajectory)

    def swings_at(self, time: float) -> dict:
        """Contact name -> the swing it is in at ``time`` [s] or makes next (none after its last)."""
        swings = {}
        for name, own in self._touchdowns.items():
            index = bisect.bisect_right([s.end_time for s in own], time)
            if index < len(own):
                swings[name] = own[index]
        return swings

    def run_summary(self, log) -> dict:
        """``walking``: :class:`~layered_locomotion.planning.walk_metrics.WalkingSummary`
        of the run (empty before a reset)."""
        if self.pattern is None:
            return {}
        return {"walking": walking_summary(log, self.pattern.steps, mass=self._mass).as_dict()}

    def step(self, state: RobotState, *, tick: int, time: float) -> PlannerOutput:
        if self._output is None:
            self.reset(initial_state=state)
        return PlannerOutput(
            tick=tick,
            contact_plan=self.contact_plan,
            com_trajectory=self.com_trajectory,
            swing_trajectories=self.swings_at(time),
        )
