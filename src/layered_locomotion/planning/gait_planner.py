"""Periodic-gait planner: contact schedule, Raibert/capture-point footholds on
the terrain, swing-foot trajectories and a velocity-command CoM reference."""

from __future__ import annotations

import math

import numpy as np

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import robot_corners
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.interfaces.planner import TrajectoryPlanner
from layered_locomotion.messages import GRAVITY, ContactPhase, ContactPlan, PlannerOutput, RobotState
from layered_locomotion.planning.gait import TROT_OFFSETS, PeriodicGait
from layered_locomotion.planning.gait_planner_config import GaitPlannerConfig
from layered_locomotion.planning.quintic import QuinticSpline
from layered_locomotion.planning.swing import SwingTrajectory
from layered_locomotion.planning.velocity_reference import VelocityCommandTrajectory
from layered_locomotion.rotations import yaw_rotation
from layered_locomotion.terrain import TerrainHeight, terrain_boxes, terrain_rng

GAIT_OFFSETS = {"trot": TROT_OFFSETS}


def base_heading(state: RobotState) -> float:
    """Yaw of the floating base from a MuJoCo ``qpos`` (wxyz quaternion) [rad]."""
    if state.qpos is None:
        return 0.0
    w, x, y, z = state.qpos[3:7]
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def planner_terrain(terrain) -> TerrainHeight:
    """Ground heights a planner can know: those of deterministic or seeded
    terrains (random terrain without a seed is unknown to the planner: flat)."""
    if getattr(terrain, "seed", 0) is None:
        return TerrainHeight([])
    # Seeded or deterministic: the generator given here is never drawn from.
    return TerrainHeight(terrain_boxes(terrain, terrain_rng(terrain, np.random.default_rng(0))))


class GaitPlanner(TrajectoryPlanner):
    """See :class:`GaitPlannerConfig`. Footholds: at the middle of each future
    stance, the foot goes under its hip on the reference trajectory, plus
    ``capture_gain √(h/g) (v_measured − v_command)``, at the terrain height.
    A foot on the ground stays where it is measured."""

    def __init__(self, config: GaitPlannerConfig, context: BuildContext) -> None:
        self.config = config
        self.corners = robot_corners(context.robot)
        offsets = GAIT_OFFSETS[config.gait]
        missing = set(offsets) - set(self.corners)
        if missing:
            raise ConfigError(
                f"gait {config.gait!r} needs contacts {sorted(offsets)}; the robot has {sorted(self.corners)}",
                path="planner.gait",
            )
        self.gait = PeriodicGait(
            offsets={n: offsets[n] for n in self.corners},
            frequency=config.frequency,
            duty_factor=config.duty_factor,
            start_time=config.start_time,
        )
        self.terrain = planner_terrain(context.scenario.terrain)
        self._hips: dict[str, np.ndarray] = {}
        self._lift_off: dict[str, tuple[float, np.ndarray]] = {}
        self._height: QuinticSpline | None = None
        self._heading0 = 0.0

    # ------------------------------------------------------------------ layer

    def reset(self, *, initial_state: RobotState) -> None:
        com = initial_state.centroidal.com_position
        self._heading0 = base_heading(initial_state)
        to_body = yaw_rotation(self._heading0).T
        self._hips = {n: (to_body @ (initial_state.contact_positions[n] - com))[:2] for n in self.corners}
        # Height of each contact point above the ground when standing (e.g. a
        # foot sphere's radius): planned footholds keep it.
        self._clearance = {
            n: float(initial_state.contact_positions[n][2] - self.terrain(*initial_state.contact_positions[n][:2]))
            for n in self.corners
        }
        feet_height = float(np.mean([initial_state.contact_positions[n][2] for n in self.corners]))
        self._nominal_height = self.config.com_height if self.config.com_height is not None else com[2] - feet_height
        self._height = QuinticSpline([0.0], [[0.0, 0.0, com[2]]])
        self._lift_off = {n: (0.0, np.array(initial_state.contact_positions[n], float)) for n in self.corners}

    def heading(self, time: float) -> float:
        """Commanded heading at ``time`` [rad]."""
        return self._heading0 + self.config.yaw_rate * max(time - self.config.start_time, 0.0)

    def step(self, state: RobotState, *, tick: int, time: float) -> PlannerOutput:
        if self._height is None:
            self.reset(initial_state=state)
        config, gait = self.config, self.gait
        moving = time >= config.start_time
        command = (config.forward_speed, config.lateral_speed) if moving else (0.0, 0.0)
        yaw_rate = config.yaw_rate if moving else 0.0
        heading = self.heading(time)
        current_height = float(self._height.sample([time]).com_position[0, 2])

        def reference(height: QuinticSpline) -> VelocityCommandTrajectory:
            return VelocityCommandTrajectory(
                start_time=time,
                origin=state.centroidal.com_position,
                heading=heading,
                body_velocity=command,
                yaw_rate=yaw_rate,
                height=height,
            )

        provisional = reference(QuinticSpline([time], [[0.0, 0.0, current_height]]))
        velocity_error = (state.com_velocity - provisional.sample([time]).com_velocity[0])[:2]
        capture = config.capture_gain * math.sqrt(self._nominal_height / -GRAVITY[2]) * velocity_error

        phases: dict[str, tuple[ContactPhase, ...]] = {}
        swings = {}
        planned_heights = []
        for name in self.corners:
            if gait.in_stance(name, time):
                self._lift_off[name] = (time, np.array(state.contact_positions[name], float))
            placements = []
            for touchdown, lift_off in gait.stance_intervals(name, time, time + config.horizon_s):
                if touchdown <= time:
                    position = np.array(state.contact_positions[name], float)
                    rotation = yaw_rotation(self.heading(time))
                else:
                    middle = 0.5 * (touchdown + lift_off)
                    sample = provisional.sample([middle]).com_position[0]
                    yaw = provisional.heading_at(middle)
                    xy = sample[:2] + yaw_rotation(yaw)[:2, :2] @ self._hips[name] + capture
                    position = np.array([xy[0], xy[1], self.terrain(xy[0], xy[1]) + self._clearance[name]])
                    rotation = yaw_rotation(yaw)
                placements.append(ContactPhase(touchdown, lift_off, position, rotation))
                planned_heights.append(position[2])
            phases[name] = tuple(placements)
            if not gait.in_stance(name, time) and placements:
                _, lift_position = self._lift_off[name]
                earlier = gait.stance_intervals(name, time - gait.period, time)
                lift_time = max((end for _, end in earlier if end <= time), default=time)
                swings[name] = SwingTrajectory(
                    start_time=lift_time,
                    end_time=placements[0].start_time,
                    start=lift_position,
                    end=placements[0].position,
                    apex=config.swing_apex,
                )
        target = float(np.mean(planned_heights)) + self._nominal_height
        self._height = QuinticSpline([time, time + config.height_blend_s], [[0, 0, current_height], [0, 0, target]])
        return PlannerOutput(
            tick=tick,
            contact_plan=ContactPlan(phases=phases, corners=self.corners),
            com_trajectory=reference(self._height),
            swing_trajectories=swings,
        )
