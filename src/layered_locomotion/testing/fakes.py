"""Recording fake layers: each appends ``(layer, tick)`` to a shared event list,
so tests can check call counts and the order of calls within a tick."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from layered_locomotion.exceptions import SolverError
from layered_locomotion.interfaces import CentroidalMpc, SimulationBackend, TrajectoryPlanner, WholeBodyController
from layered_locomotion.messages import (
    CentroidalState,
    ContactPhase,
    ContactPlan,
    MpcSolution,
    PlannerOutput,
    RobotState,
    SolverStats,
    WbcCommand,
)
from layered_locomotion.planning.quintic import QuinticSpline


@dataclass
class EventLog:
    """Shared record of ``(layer, tick)`` calls, plus what each consumer saw."""

    events: list[tuple[str, int]] = field(default_factory=list)
    seen: list[tuple[str, int, int]] = field(default_factory=list)  # (consumer, tick, producer tick)

    def count(self, layer: str) -> int:
        return sum(1 for name, _ in self.events if name == layer)

    def ticks(self, layer: str) -> list[int]:
        return [tick for name, tick in self.events if name == layer]


def standing_plan(*, names=("left_foot", "right_foot"), height: float = 0.5) -> PlannerOutput:
    """Both feet down forever, a constant CoM reference."""
    phases = {
        name: (ContactPhase(0.0, np.inf, np.array([0.0, 0.1 * (1 - 2 * i), 0.0])),)
        for i, name in enumerate(names)
    }
    corners = {name: np.zeros((1, 3)) for name in names}
    return PlannerOutput(
        tick=0,
        contact_plan=ContactPlan(phases=phases, corners=corners),
        com_trajectory=QuinticSpline([0.0], [[0.0, 0.0, height]]),
    )


def still_state(tick: int, base_dt: float, *, names=("left_foot", "right_foot"), mass: float = 1.0) -> RobotState:
    return RobotState(
        tick=tick,
        time=tick * base_dt,
        mass=mass,
        centroidal=CentroidalState(np.array([0.0, 0.0, 0.5]), np.zeros(3), np.zeros(3)),
        contact_positions={n: np.zeros(3) for n in names},
        contact_rotations={n: np.eye(3) for n in names},
        contacts_active={n: True for n in names},
    )


class FakePlanner(TrajectoryPlanner):
    def __init__(self, log: EventLog) -> None:
        self.log = log
        self.plan = standing_plan()

    def initial_plan(self) -> PlannerOutput:
        return self.plan

    def step(self, state, *, tick, time):
        self.log.events.append(("planner", tick))
        return PlannerOutput(tick=tick, contact_plan=self.plan.contact_plan, com_trajectory=self.plan.com_trajectory)


class FakeMpc(CentroidalMpc):
    """Returns constant weight-supporting forces; fails (raises
    :class:`SolverError`) on the ticks listed in ``fail_at``."""

    def __init__(self, log: EventLog, *, fail_at: frozenset[int] = frozenset(), horizon: int = 3) -> None:
        super().__init__()
        self.log = log
        self.fail_at = fail_at
        self.horizon = horizon

    def solve(self, state, plan, *, tick, time):
        self.log.events.append(("mpc", tick))
        self.log.seen.append(("mpc", tick, plan.tick))
        if tick in self.fail_at:
            raise SolverError("fake failure", problem="fake_mpc", status="Fake_Failure")
        forces = np.zeros((self.horizon, 1, 3))
        forces[:, :, 2] = 9.81 * state.mass / 2
        names = plan.contact_plan.contact_names
        return MpcSolution(
            tick=tick,
            knot_dt=0.01,
            corner_forces={n: forces.copy() for n in names},
            contact_positions={n: np.zeros((self.horizon + 1, 3)) for n in names},
            footholds={n: np.zeros(3) for n in names},
            com_position=np.zeros((self.horizon + 1, 3)),
            com_velocity=np.zeros((self.horizon + 1, 3)),
            angular_momentum=np.zeros((self.horizon + 1, 3)),
            stats=SolverStats(True, "Solve_Succeeded", 1, 0.0),
        )


class FakeWbc(WholeBodyController):
    def __init__(self, log: EventLog) -> None:
        self.log = log

    def step(self, state, plan, mpc, *, tick, time):
        self.log.events.append(("wbc", tick))
        self.log.seen.append(("wbc", tick, mpc.tick))
        return WbcCommand(tick=tick, corner_forces={n: f[0] for n, f in mpc.corner_forces.items()})


class FakeSim(SimulationBackend):
    """Does not move; reports the tick at the end of each of its periods."""

    def __init__(self, log: EventLog, *, base_dt: float, period_ticks: int) -> None:
        self.log = log
        self.base_dt = base_dt
        self.period_ticks = period_ticks
        self.commands: list[WbcCommand] = []

    def reset(self, *, plan=None):
        return still_state(0, self.base_dt)

    def step(self, command, *, tick, time):
        self.log.events.append(("sim", tick))
        self.log.seen.append(("sim", tick, command.tick))
        self.commands.append(command)
        return still_state(tick + self.period_ticks, self.base_dt)


def constant_mpc(state, corners, *, tick: int, force_per_corner, horizon: int = 10) -> MpcSolution:
    """An MPC 'solution' asking ``force_per_corner`` [N] at every corner of
    ``corners`` (contact name -> corners) at every knot, the CoM kept still."""
    com = state.centroidal.com_position
    return MpcSolution(
        tick=tick,
        knot_dt=0.05,
        corner_forces={k: np.tile(force_per_corner, (horizon, len(c), 1)) for k, c in corners.items()},
        contact_positions={k: np.tile(state.contact_positions[k], (horizon + 1, 1)) for k in corners},
        footholds=dict(state.contact_positions),
        com_position=np.tile(com, (horizon + 1, 1)),
        com_velocity=np.zeros((horizon + 1, 3)),
        angular_momentum=np.zeros((horizon + 1, 3)),
        stats=SolverStats(True, "fake", 0, 0.0),
    )
