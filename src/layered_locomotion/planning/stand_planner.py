"""Planner for standing: fixed contacts at the initial feet, constant CoM."""

from __future__ import annotations

from dataclasses import replace
from typing import Mapping, Sequence

import numpy as np

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import ModelRobot, robot_corners
from layered_locomotion.interfaces.planner import TrajectoryPlanner
from layered_locomotion.messages import (
    CentroidalReference,
    ComTrajectory,
    ContactPhase,
    ContactPlan,
    PlannerOutput,
    RobotState,
)
from layered_locomotion.planning.stand_planner_config import StandPlannerConfig
from layered_locomotion.rotations import yaw_only


class ConstantCom(ComTrajectory):
    """A CoM reference that stays at one point with zero velocity and acceleration."""

    def __init__(self, position: np.ndarray) -> None:
        self.position = np.asarray(position, dtype=float).copy()

    def sample(self, times: Sequence[float] | np.ndarray) -> CentroidalReference:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        n = len(times)
        zeros = np.zeros((n, 3))
        return CentroidalReference(times, np.tile(self.position, (n, 1)), zeros, zeros, zeros)


class StandPlanner(TrajectoryPlanner):
    """Contacts fixed where they are at reset, CoM reference constant at the
    initial CoM (plus the configured offset/height). Before a measurement exists,
    a ``kind: model`` robot's nominal configuration gives the initial plan."""

    def __init__(self, config: StandPlannerConfig, context: BuildContext) -> None:
        self.config = config
        self.robot = context.robot
        self.corners = robot_corners(context.robot)
        self._output: PlannerOutput | None = None

    def _plan(self, com: np.ndarray, positions: Mapping[str, np.ndarray], rotations: Mapping[str, np.ndarray]) -> PlannerOutput:
        phases = {
            name: (ContactPhase(0.0, float("inf"), np.asarray(positions[name]), yaw_only(np.asarray(rotations[name]))),)
            for name in self.corners
        }
        target = np.asarray(com, dtype=float).copy()
        if self.config.com_height is not None:
            target[2] = np.mean([positions[name][2] for name in self.corners]) + self.config.com_height
        target += np.asarray(self.config.com_offset)
        return PlannerOutput(
            tick=0, contact_plan=ContactPlan(phases=phases, corners=self.corners), com_trajectory=ConstantCom(target)
        )

    def initial_plan(self) -> PlannerOutput | None:
        if not isinstance(self.robot, ModelRobot):
            return None
        import pinocchio as pin

        model = self.robot.robot_model()
        qpos = model.nominal_configuration()
        q, _ = model.mujoco_to_pinocchio(qpos, np.zeros(model.nv))
        data = model.pin_model.createData()
        com = pin.centerOfMass(model.pin_model, data, q)
        pin.updateFramePlacements(model.pin_model, data)
        positions = {n: data.oMf[f].translation.copy() for n, f in zip(model.contact_names, model.contact_frame_ids)}
        rotations = {n: data.oMf[f].rotation.copy() for n, f in zip(model.contact_names, model.contact_frame_ids)}
        return self._plan(com, positions, rotations)

    def reset(self, *, initial_state: RobotState) -> None:
        self._output = self._plan(
            initial_state.centroidal.com_position, initial_state.contact_positions, initial_state.contact_rotations
        )

    def step(self, state: RobotState, *, tick: int, time: float) -> PlannerOutput:
        if self._output is None:
            self.reset(initial_state=state)
        return replace(self._output, tick=tick)
