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
    """

    steps: tuple[PlannedStep, ...]
    zmp_times: np.ndarray
    zmp_points: np.ndarray
    heading: float
    initial_feet: dict[str, np.ndarray]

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
    """The steps and ZMP path of a straight walk along ``heading`` [rad].

    Args:
        feet: the two contacts' names -> positions at reset [m]; the one to
            the left of the heading is the left foot.
        step_length: how far [m] each step lands ahead of the other foot.
        steps: number of steps; the last lands level with the other foot.
        first_swing: ``"left"`` or ``"right"``.
        start_time: first ZMP shift starts [s]; swing_duration, double_support_s,
            shift_s: [s] (see :class:`~layered_locomotion.planning.walk_planner_config.WalkPlannerConfig`).
        zmp_inset: ZMP offset from a stance sole's centre towards the midline [m].

    The ZMP stays between the feet until ``start_time``, moves onto the first
    stance foot over ``shift_s``, stays on the stance foot during each single
    support, moves to the landed foot during each double support and, after
    the last step, back between the feet over ``shift_s``.
    """
    names = list(feet)
    forward = np.array([np.cos(heading), np.sin(heading), 0.0])
    left_axis = np.array([-forward[1], forward[0], 0.0])
    middle = 0.5 * (feet[names[0]] + feet[names[1]])
    left, right = sorted(names, key=lambda n: -float(left_axis @ (feet[n] - middle)))
    swinging = [right, left] if first_swing == "right" else [left, right]
    where = {n: np.array(feet[n], float) for n in names}

    def support(name: str) -> np.ndarray:
        """ZMP on the sole of ``name``, moved ``zmp_inset`` towards the midline."""
        side = 1.0 if name == left else -1.0
        return (where[name] - side * zmp_inset * left_axis)[:2]

    times, points = [0.0], [middle[:2].copy()]

    def waypoint(time: float, point: np.ndarray) -> None:
        if time > times[-1]:
            times.append(time)
            points.append(np.array(point, float))

    waypoint(start_time, middle[:2])
    if steps < 1:
        raise InfeasibleRequestError(f"a walk needs at least one step, got {steps}")
    planned = []
    lift = start_time + shift_s
    for j in range(steps):
        foot, stance = swinging[j % 2], swinging[(j + 1) % 2]
        advance = (j + 1 if j < steps - 1 else j) * step_length
        end = np.array(feet[foot], float) + advance * forward
        touchdown = lift + swing_duration
        waypoint(lift, support(stance))
        waypoint(touchdown, support(stance))
        planned.append(PlannedStep(foot, lift, touchdown, where[foot].copy(), end))
        where[foot] = end
        lift = touchdown + double_support_s
    waypoint(planned[-1].touchdown_time + shift_s, 0.5 * (where[left] + where[right])[:2])
    return WalkPattern(
        steps=tuple(planned),
        zmp_times=np.array(times),
        zmp_points=np.array(points),
        heading=float(heading),
        initial_feet={n: np.array(feet[n], float) for n in names},
    )
