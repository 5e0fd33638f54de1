"""Planner of a biped walk (straight, turning or onto listed footsteps):
footsteps, flat-foot swings and an LIPM CoM reference."""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import robot_corners
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.interfaces.planner import TrajectoryPlanner
from layered_locomotion.messages import GRAVITY, FootTrajectory, PlannerOutput, RobotState
from layered_locomotion.planning.gait_planner import base_heading
from layered_locomotion.planning.lipm import LipmComTrajectory
from layered_locomotion.planning.swing import ShiftedSwing
from layered_locomotion.planning.walk_metrics import walking_summary
from layered_locomotion.planning.walk_pattern import Foothold, WalkPattern, feet_sides, straight_walk, walk_through
from layered_locomotion.planning.walk_planner_config import FootstepEntry, WalkPlannerConfig, step_problem
from layered_locomotion.rotations import yaw_rotation


class WalkPlanner(TrajectoryPlanner):
    """See :class:`WalkPlannerConfig`. The whole walk is planned at reset from
    the measured feet, CoM and base heading: the contact plan (stance phases
    at the footsteps, each sole at its footstep's yaw), one swing per step
    (:class:`~layered_locomotion.planning.swing.SwingTrajectory`: C2, zero
    velocity at lift-off and touchdown, ``swing_apex`` high) and the CoM of a
    linear inverted pendulum over the ZMP path of the footsteps
    (:class:`~layered_locomotion.planning.lipm.LipmComTrajectory`), at the
    heading that follows the feet
    (:class:`~layered_locomotion.planning.walk_pattern.FootstepHeading`).
    Each call hands the swing of every foot that is in the air or lifts
    next, after moving footsteps when ``step_adjustment`` asks. Subclasses
    may plan the CoM otherwise (:meth:`_com_reference`)."""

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
        self.pattern = self._plan_pattern(feet, heading)
        self.com_trajectory = self._com_reference(com, height=float(com[2]) - feet_height)
        self.adjustments = 0
        self._adjusted: set[int] = set()  # steps adjusted once already (a step moves at most once)
        self._use_pattern(self.pattern.swings(apex=config.swing_apex))
        self._output = PlannerOutput(tick=0, contact_plan=self.contact_plan, com_trajectory=self.com_trajectory)

    def _plan_pattern(self, feet: dict[str, np.ndarray], heading: float) -> WalkPattern:
        """The walk from the feet at reset [m] and the base heading [rad]."""
        config = self.config
        timing = {"start_time": config.start_time, "swing_duration": config.swing_duration,
                  "double_support_s": config.double_support_s, "shift_s": config.shift_s,
                  "zmp_inset": config.zmp_inset}
        if config.footsteps is None:
            return straight_walk(feet, heading=heading, step_length=config.step_length, step_yaw=config.step_yaw,
                                 steps=config.steps, first_swing=config.first_swing, **timing)
        return walk_through(feet, self._listed_footholds(feet, heading), heading=heading, **timing)

    def _listed_footholds(self, feet: dict[str, np.ndarray], heading: float) -> list[Foothold]:
        """``footsteps`` in the world: the start frame is the feet's midpoint
        at reset along ``heading`` [rad]; each foot keeps its height. The first
        step is checked against the foot it stands on (the others were at validation)."""
        sides = dict(zip(("left", "right"), feet_sides(feet, heading=heading)))
        middle = 0.5 * sum(feet.values())
        rotation = yaw_rotation(heading)
        first = self.config.footsteps[0]
        stance_side = "right" if first.foot == "left" else "left"
        x, y, _ = rotation.T @ (feet[sides[stance_side]] - middle)
        problem = step_problem(first, FootstepEntry(foot=stance_side, x=x, y=y), **self.config.step_limits())
        if problem is not None:
            raise ConfigError(f"{problem} (where it stands at reset)", path="planner.footsteps[0]")
        footholds = []
        for entry in self.config.footsteps:
            name = sides[entry.foot]
            position = middle + rotation @ np.array([entry.x, entry.y, 0.0])
            position[2] = feet[name][2]
            footholds.append(Foothold(name, position, heading + entry.yaw))
        return footholds

    def _com_reference(self, com: np.ndarray, *, height: float):
        """The CoM reference of ``self.pattern`` from the CoM at reset [m]
        (its height above the feet ``height`` [m]): the LIPM over the ZMP path."""
        return LipmComTrajectory(
            zmp_times=self.pattern.zmp_times,
            zmp_points=self.pattern.zmp_points,
            initial_com=com,
            height=height,
            heading=self.pattern.heading_path(),
        )

    def _use_pattern(self, swings) -> None:
        """Contact plan and swings (one per step of ``self.pattern``) in effect."""
        self.contact_plan = self.pattern.contact_plan(self.corners)
        self.swings = tuple(swings)
        self._touchdowns = {
            name: [s for s, step in zip(self.swings, self.pattern.steps) if step.contact == name] for name in self.corners
        }

    def _adjust_steps(self, state: RobotState, time: float) -> None:
        """Step adjustment (see :class:`WalkPlannerConfig`), in single support."""
        config, pattern = self.config, self.pattern
        index = next((j for j, s in enumerate(pattern.steps) if s.lift_time <= time < s.touchdown_time), None)
        if index is None or index in self._adjusted:
            return
        step = pattern.steps[index]
        if time > step.touchdown_time - config.adjustment_deadline_s:
            return
        reference, omega = self.com_trajectory, self.com_trajectory.omega
        position, velocity, _ = reference.horizontal([time])
        com, com_velocity = state.centroidal.com_position[:2], state.com_velocity[:2]
        offset = (com + com_velocity / omega) - (position[0] + velocity[0] / omega)
        if np.linalg.norm(offset) < config.adjustment_threshold:
            return
        shift = self._bounded_shift(index, offset * math.exp(omega * (step.touchdown_time - time)), time)
        self.pattern = pattern.shifted(index, shift)
        swings = list(self.pattern.swings(apex=config.swing_apex))
        swings[index] = ShiftedSwing(self.swings[index], self.pattern.steps[index].end - self.swings[index].end)
        self._use_pattern(swings)
        # The CoM reference restarts from the measured state over the new ZMP path.
        times, points = self.pattern.zmp_times, self.pattern.zmp_points
        later = times > time
        now = np.array([np.interp(time, times, points[:, k]) for k in range(2)])
        self.com_trajectory = LipmComTrajectory(
            zmp_times=np.concatenate([[time], times[later]]),
            zmp_points=np.vstack([now, points[later]]),
            initial_com=np.array([com[0], com[1], reference.initial_com[2]]),
            initial_velocity=com_velocity,
            height=-GRAVITY[2] / omega**2,
            heading=self.pattern.heading_path(),
        )
        self._adjusted.add(index)
        self.adjustments += 1

    def _bounded_shift(self, index: int, shift: np.ndarray, time: float) -> np.ndarray:
        """``shift`` [m] of step ``index`` cut to ``max_adjustment``, then moved
        out so the landing foot stays ``min_step_width`` to its side of the stance foot."""
        config, pattern = self.config, self.pattern
        step = pattern.steps[index]
        shift = shift * min(1.0, config.max_adjustment / float(np.linalg.norm(shift)))
        other = next(n for n in self.corners if n != step.contact)
        stance = self.contact_plan.current_or_next_phase(other, time).position
        left_axis = pattern.foot_left_axis(other, time)[:2]
        side = 1.0 if step.contact == pattern.left else -1.0
        width = side * float(left_axis @ (step.end[:2] + shift - stance[:2]))
        if width < config.min_step_width:
            shift = shift + side * (config.min_step_width - width) * left_axis
        return shift

    def swings_at(self, time: float) -> dict[str, FootTrajectory]:
        """Contact name -> the swing it is in at ``time`` [s] or makes next (none after its last)."""
        swings = {}
        for name, own in self._touchdowns.items():
            index = bisect.bisect_right([s.end_time for s in own], time)
            if index < len(own):
                swings[name] = own[index]
        return swings

    def run_summary(self, log: Mapping[str, np.ndarray]) -> dict[str, Any]:
        """``walking``: :class:`~layered_locomotion.planning.walk_metrics.WalkingSummary`
        of the run (empty before a reset)."""
        if self.pattern is None:
            return {}
        summary = walking_summary(log, self.pattern.steps, mass=self._mass).as_dict()
        return {"walking": {**summary, "step_adjustments": self.adjustments}}

    def step(self, state: RobotState, *, tick: int, time: float) -> PlannerOutput:
        if self._output is None:
            self.reset(initial_state=state)
        if self.config.step_adjustment:
            self._adjust_steps(state, time)
        return PlannerOutput(
            tick=tick,
            contact_plan=self.contact_plan,
            com_trajectory=self.com_trajectory,
            swing_trajectories=self.swings_at(time),
        )
