"""Reduced centroidal simulator.

The true centroidal dynamics (see :mod:`layered_locomotion.centroidal.dynamics`)
of a floating mass, with the commanded corner forces held constant over each
sim period. With constant forces the CoM moves with constant acceleration, so
the integration over one period is exact::

    c(t)     = c0 + v0 t + a t²/2,       a = (Σ f + m g + θ) / m
    h_lin(t) = h_lin0 + (Σ f + m g + θ) t
    h_ang(t) = h_ang0 + Σ p_i × f_i t − (∫c) × Σ f,   ∫c = c0 t + v0 t²/2 + a t³/6

Feet: a contact is placed at the commanded foothold when it lands and stays
there while active; a swinging foot is reported at its latest commanded
foothold. Forces on contacts that are not on the ground are ignored. The
scenario's constant force ``θ`` acts on the CoM from ``com_force_start_s`` on,
and its pushes act on the CoM while active (a push is held over a whole sim
period when active at its start).
"""

from __future__ import annotations

import numpy as np

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import robot_corners
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.interfaces.sim import SimulationBackend
from layered_locomotion.messages import GRAVITY, CentroidalState, PlannerOutput, RobotState, WbcCommand
from layered_locomotion.sim.centroidal_config import CentroidalSimConfig


class CentroidalSimulator(SimulationBackend):
    """Exact integration of the floating-mass centroidal dynamics."""

    def __init__(self, config: CentroidalSimConfig, context: BuildContext) -> None:
        self.config = config
        self.mass = float(context.robot.mass)
        self.corners = robot_corners(context.robot)
        self.base_dt = context.base_dt
        self.period_ticks = context.period_ticks
        self.dt = context.layer_dt
        self.external_force = np.asarray(context.scenario.com_force, dtype=float)
        self.external_force_start = context.scenario.com_force_start_s
        self.pushes = tuple(context.scenario.pushes)

    def reset(self, *, plan: PlannerOutput | None = None) -> RobotState:
        if plan is None:
            raise ConfigError(
                "the centroidal simulator needs a planner whose plan at t = 0 is known "
                "(it places the feet and the CoM from it)",
                path="planner",
            )
        contact_plan = plan.contact_plan
        self.positions = {}
        self.rotations = {}
        self.active = {}
        for name in self.corners:
            phase = contact_plan.current_or_next_phase(name, 0.0)
            self.positions[name] = phase.position.copy()
            self.rotations[name] = phase.rotation.copy()
            self.active[name] = contact_plan.is_active(name, 0.0)
        self.com = plan.com_trajectory.sample([0.0]).com_position[0].copy()
        self.initial_height = float(self.com[2])
        self.linear_momentum = np.zeros(3)
        self.angular_momentum = np.zeros(3)
        self.applied = {name: np.zeros(3) for name in self.corners}
        return self._measure(0)

    def step(self, command: WbcCommand, *, tick: int, time: float) -> RobotState:
        if command.contacts_active is not None:
            for name, active in command.contacts_active.items():
                landing = active and not self.active[name]
                if (landing or not active) and command.footholds and name in command.footholds:
                    self.positions[name] = np.array(command.footholds[name], dtype=float)
                self.active[name] = bool(active)
        contact_force = np.zeros(3)
        moment = np.zeros(3)  # Σ p_i × f_i
        self.applied = {name: np.zeros(3) for name in self.corners}
        if command.corner_forces is not None:
            for name, forces in command.corner_forces.items():
                if not self.active.get(name, False):
                    continue
                points = self.positions[name] + self.corners[name] @ self.rotations[name].T
                self.applied[name] = forces.sum(axis=0)
                contact_force += self.applied[name]
                moment += np.cross(points, forces).sum(axis=0)
        total = contact_force + self.mass * GRAVITY
        if time >= self.external_force_start:
            total = total + self.external_force
        for push in self.pushes:
            if push.is_active(time):
                total = total + np.asarray(push.force, dtype=float)
        dt, m = self.dt, self.mass
        velocity = self.linear_momentum / m
        acceleration = total / m
        com_integral = self.com * dt + velocity * dt**2 / 2 + acceleration * dt**3 / 6
        self.angular_momentum = self.angular_momentum + moment * dt - np.cross(com_integral, contact_force)
        self.com = self.com + velocity * dt + acceleration * dt**2 / 2
        self.linear_momentum = self.linear_momentum + total * dt
        return self._measure(tick + self.period_ticks)

    def _measure(self, tick: int) -> RobotState:
        diverged = not (np.all(np.isfinite(self.com)) and np.all(np.isfinite(self.angular_momentum)))
        fallen = (
            diverged
            or abs(self.com[2] - self.initial_height) > self.config.fall_height_error
            or np.linalg.norm(self.angular_momentum) / self.mass > self.config.max_angular_momentum_per_mass
        )
        return RobotState(
            tick=tick,
            time=tick * self.base_dt,
            mass=self.mass,
            centroidal=CentroidalState(self.com, self.linear_momentum, self.angular_momentum),
            contact_positions={k: v.copy() for k, v in self.positions.items()},
            contact_rotations={k: v.copy() for k, v in self.rotations.items()},
            contacts_active=dict(self.active),
            fallen=bool(fallen),
            contact_forces={k: v.copy() for k, v in self.applied.items()},
        )
