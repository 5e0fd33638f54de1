"""The footsteps and ZMP path of a straight biped walk."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from layered_locomotion.exceptions import InfeasibleRequestError
from layered_locomotion.messages import ContactPhase, ContactPlan
from layered_locomotion.planning.swing import SwingTrajectory
from layered_locomotion.rotations import yaw_rotation


class PlannedStep(NamedTuple):
    """One step: a foot lifts at ``lift_time`` [s] from ``start`` [m] and
    lands at ``touchdown_time`` [s] on ``end`` [m] (contact frame origins, world)."""

    contact: str
    lift_time: float
    touchdown_time: float
    start: np.ndarray
    end: np.ndarray


class WalkPattern(NamedTuple):
    """A straight walk: steps in time order, the ZMP waypoints and the heading.

    Attributes:
        steps: the steps, alternating feet.
        zmp_times: [s], (n,). zmp_points: [m], (n, 2): linear in between,
            constant after the last.
        heading: walking direction and feet's yaw [rad].
        initial_feet: contact name -> its position at reset [m].
        left: the name of the left foot.
        start_time, shift_s, zmp_inset: as given to :func:`straight_walk`.
    """

    steps: tuple[PlannedStep, ...]
    zmp_times: np.ndarray
    zmp_points: np.ndarray
    heading: float
    initial_feet: dict[str, np.ndarray]
    left: str
    start_time: float
    shift_s: float
    zmp_inset: float

    def contact_plan(self, corners: dict[str, np.ndarray]) -> ContactPlan:
        """Stance phases between the steps; every foot keeps the walk's heading."""
        rotation = yaw_rotation(self.heading)
        phases: dict[str, list[ContactPhase]] = {}
        for name, position in self.initial_feet.items():
            begin, where = 0.0, position
            phases[name] = []
            for step in (s for s in self.steps if s.contact == name):
                phases[name].append(ContactPhase(begin, step.lift_time, where, rotation))
                begin, where = step.touchdown_time, step.end
            phases[name].append(ContactPhase(begin, np.inf, where, rotation))
        return ContactPlan(phases={n: tuple(p) for n, p in phases.items()}, corners=corners)

    def swings(self, *, apex: float) -> tuple[SwingTrajectory, ...]:
        """One swing per step (flat sole: the orientation is the phase's)."""
        return tuple(
            SwingTrajectory(start_time=s.lift_time, end_time=s.touchdown_time, start=s.start, end=s.end, apex=apex)
            for s in self.steps
        )

    @property
    def left_axis(self) -> np.ndarray:
        """Unit vector to the left of the heading, (3,)."""
        return np.array([-np.sin(self.heading), np.cos(self.heading), 0.0])

    def shifted(self, index: int, shift: np.ndarray) -> "WalkPattern":
        """The walk with step ``index`` and every later one landing ``shift``
        [m] (horizontal) further, each foot's later steps starting where it
        landed, and the ZMP path that follows."""
        offset = np.array([shift[0], shift[1], 0.0])
        steps, where = [], {n: p.copy() for n, p in self.initial_feet.items()}
        for j, step in enumerate(self.steps):
            end = step.end + offset if j >= index else step.end
            steps.append(step._replace(start=where[step.contact].copy(), end=end))
            where[step.contact] = end
        return self._replace(steps=tuple(steps)).with_zmp_path()

    def with_zmp_path(self) -> "WalkPattern":
        """This walk with the ZMP path of its steps: between the feet until
        ``start_time``, onto the first stance foot over ``shift_s``, on the
        stance foot in each single support, to the landed foot in each double
        support and, after the last step, back between the feet over ``shift_s``."""
        left_axis = self.left_axis
        where = {n: p.copy() for n, p in self.initial_feet.items()}
        middle = 0.5 * sum(where.values())

        def support(name: str) -> np.ndarray:
            """ZMP on the sole of ``name``, moved ``zmp_inset`` towards the midline."""
            side = 1.0 if name == self.left else -1.0
            return (where[name] - side * self.zmp_inset * left_axis)[:2]

        times, points = [0.0], [middle[:2].copy()]

        def waypoint(time: float, point: np.ndarray) -> None:
            if time > times[-1]:
                times.append(time)
                points.append(np.array(point, float))

        waypoint(self.start_time, middle[:2])
        for step in self.steps:
            stance = next(n for n in where if n != step.contact)
            waypoint(step.lift_time, support(stance))
            waypoint(step.touchdown_time, support(stance))
            where[step.contact] = step.end
        waypoint(self.steps[-1].touchdown_time + self.shift_s, 0.5 * sum(where.values())[:2])
        return self._replace(zmp_times=np.array(times), zmp_points=np.array(points))


def straight_walk(
    feet: dict[str, np.ndarray],
    *,
    heading: float,
    step_length: float,
    steps: int,
    first_swing: str,
    start_time: float,
    swing_duration: float,
    double_support_s: float,
    shift_s: float,
    zmp_inset: float = 0.0,
) -> WalkPattern:
    """The steps and ZMP path (:meth:`WalkPattern.with_zmp_path`) of a
    straight walk along ``heading`` [rad].

    Args:
        feet: the two contacts' names -> positions at reset [m]; the one to
            the left of the heading is the left foot.
        step_length: how far [m] each step lands ahead of the other foot.
        steps: number of steps; the last lands level with the other foot.
        first_swing: ``"left"`` or ``"right"``.
        start_time: first ZMP shift starts [s]; swing_duration, double_support_s,
            shift_s: [s] (see :class:`~layered_locomotion.planning.walk_planner_config.WalkPlannerConfig`).
        zmp_inset: ZMP offset from a stance sole's centre towards the midline [m].
    """
    if steps < 1:
        raise InfeasibleRequestError(f"a walk needs at least one step, got {steps}")
    names = list(feet)
    forward = np.array([np.cos(heading), np.sin(heading), 0.0])
    left_axis = np.array([-forward[1], forward[0], 0.0])
    middle = 0.5 * (feet[names[0]] + feet[names[1]])
    left, right = sorted(names, key=lambda n: -float(left_axis @ (feet[n] - middle)))
    swinging = [right, left] if first_swing == "right" else [left, right]
    where = {n: np.array(feet[n], float) for n in names}
    planned = []
    lift = start_time + shift_s
    for j in range(steps):
        foot = swinging[j % 2]
        advance = (j + 1 if j < steps - 1 else j) * step_length
        end = np.array(feet[foot], float) + advance * forward
        touchdown = lift + swing_duration
        planned.append(PlannedStep(foot, lift, touchdown, where[foot].copy(), end))
        where[foot] = end
        lift = touchdown + double_support_s
    return WalkPattern(
        steps=tuple(planned),
        zmp_times=np.zeros(0),
        zmp_points=np.zeros((0, 2)),
        heading=float(heading),
        initial_feet={n: np.array(feet[n], float) for n in names},
        left=left,
        start_time=float(start_time),
        shift_s=float(shift_s),
        zmp_inset=float(zmp_inset),
    ).with_zmp_path()
