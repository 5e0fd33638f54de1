"""The footsteps, ZMP path and heading of a biped walk: straight, turning or
from a list of footsteps."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from layered_locomotion.exceptions import InfeasibleRequestError
from layered_locomotion.messages import ContactPhase, ContactPlan
from layered_locomotion.planning.swing import SwingTrajectory, quintic_blend
from layered_locomotion.rotations import yaw_rotation


class PlannedStep(NamedTuple):
    """One step: a foot lifts at ``lift_time`` [s] from ``start`` [m] and
    lands at ``touchdown_time`` [s] on ``end`` [m] (contact frame origins,
    world), its sole turned to ``yaw`` [rad] (world)."""

    contact: str
    lift_time: float
    touchdown_time: float
    start: np.ndarray
    end: np.ndarray
    yaw: float


class Foothold(NamedTuple):
    """Where a step lands: ``contact``'s frame origin at ``position`` [m]
    (world, (3,)), its sole at ``yaw`` [rad] (world)."""

    contact: str
    position: np.ndarray
    yaw: float


class FootstepHeading:
    """The base heading of a walk [rad]: the mean of the two feet's yaws, the
    swinging foot's yaw blended from lift-off to touchdown (the swings'
    quintic, zero rate at both ends), so heading, yaw rate and yaw
    acceleration are continuous; constant when no foot turns.

    Args:
        heading: the feet's yaw at reset [rad].
        steps: the walk's steps (their ``yaw``), in time order.
    """

    def __init__(self, heading: float, steps: Sequence[PlannedStep]) -> None:
        self.initial = float(heading)
        yaw = {}
        self._turns = []  # (lift, touchdown, heading before, change of heading)
        current = self.initial
        for step in steps:
            before = yaw.get(step.contact, self.initial)
            change = 0.5 * (step.yaw - before)
            self._turns.append((step.lift_time, step.touchdown_time, current, change))
            current = current + change
            yaw[step.contact] = step.yaw
        self._lifts = [turn[0] for turn in self._turns]
        self.final = current

    def _turn(self, time: float):
        index = int(np.searchsorted(self._lifts, time, side="right")) - 1
        return None if index < 0 else self._turns[index]

    def heading_at(self, time: float) -> float:
        """Heading at ``time`` [s] [rad]."""
        turn = self._turn(time)
        if turn is None:
            return self.initial
        lift, touchdown, before, change = turn
        value, _, _ = quintic_blend((time - lift) / (touchdown - lift))
        return before + value * change

    def yaw_rate_at(self, time: float) -> float:
        """Yaw rate at ``time`` [s] [rad/s]."""
        turn = self._turn(time)
        if turn is None or time > turn[1]:
            return 0.0
        lift, touchdown, _, change = turn
        _, first, _ = quintic_blend((time - lift) / (touchdown - lift))
        return first / (touchdown - lift) * change


class WalkPattern(NamedTuple):
    """A walk: steps in time order, the ZMP waypoints and the heading at reset.

    Attributes:
        steps: the steps, alternating feet.
        zmp_times: [s], (n,). zmp_points: [m], (n, 2): linear in between,
            constant after the last.
        heading: walking direction at reset and the feet's yaw then [rad].
        initial_feet: contact name -> its position at reset [m].
        left: the name of the left foot.
        start_time, shift_s, zmp_inset: as given to :func:`walk_through`.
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
        """Stance phases between the steps, at the walk's heading until a
        foot's first step and at its step's ``yaw`` after each."""
        phases: dict[str, list[ContactPhase]] = {}
        for name, position in self.initial_feet.items():
            begin, where, rotation = 0.0, position, yaw_rotation(self.heading)
            phases[name] = []
            for step in (s for s in self.steps if s.contact == name):
                phases[name].append(ContactPhase(begin, step.lift_time, where, rotation))
                begin, where, rotation = step.touchdown_time, step.end, yaw_rotation(step.yaw)
            phases[name].append(ContactPhase(begin, np.inf, where, rotation))
        return ContactPlan(phases={n: tuple(p) for n, p in phases.items()}, corners=corners)

    def heading_path(self) -> FootstepHeading:
        """The base heading that follows the feet (:class:`FootstepHeading`)."""
        return FootstepHeading(self.heading, self.steps)

    def swings(self, *, apex: float) -> tuple[SwingTrajectory, ...]:
        """One swing per step (flat sole: the orientation is the phase's)."""
        return tuple(
            SwingTrajectory(start_time=s.lift_time, end_time=s.touchdown_time, start=s.start, end=s.end, apex=apex)
            for s in self.steps
        )

    @property
    def left_axis(self) -> np.ndarray:
        """Unit vector to the left of the heading at reset, (3,)."""
        return _left_axis(self.heading)

    def foot_left_axis(self, name: str, time: float) -> np.ndarray:
        """Unit vector to the left of foot ``name``'s sole where it stands or
        last stood at ``time`` [s], (3,)."""
        yaw = self.heading
        for step in self.steps:
            if step.contact == name and step.touchdown_time <= time:
                yaw = step.yaw
        return _left_axis(yaw)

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
        where = {n: p.copy() for n, p in self.initial_feet.items()}
        yaw = {n: self.heading for n in self.initial_feet}
        middle = 0.5 * sum(where.values())

        def support(name: str) -> np.ndarray:
            """ZMP on the sole of ``name``, moved ``zmp_inset`` towards the
            midline (along the sole's own lateral axis)."""
            side = 1.0 if name == self.left else -1.0
            return (where[name] - side * self.zmp_inset * _left_axis(yaw[name]))[:2]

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
            yaw[step.contact] = step.yaw
        waypoint(self.steps[-1].touchdown_time + self.shift_s, 0.5 * sum(where.values())[:2])
        return self._replace(zmp_times=np.array(times), zmp_points=np.array(points))


def _left_axis(yaw: float) -> np.ndarray:
    """Unit vector to the left of ``yaw`` [rad], (3,)."""
    return np.array([-np.sin(yaw), np.cos(yaw), 0.0])


def feet_sides(feet: dict[str, np.ndarray], *, heading: float) -> tuple[str, str]:
    """The names of the (left, right) feet: the left one is to the left of
    ``heading`` [rad] from the feet's midpoint."""
    names = list(feet)
    left_axis = _left_axis(heading)
    middle = 0.5 * (feet[names[0]] + feet[names[1]])
    left, right = sorted(names, key=lambda n: -float(left_axis @ (feet[n] - middle)))
    return left, right


def walk_through(
    feet: dict[str, np.ndarray],
    footholds: Sequence[Foothold],
    *,
    heading: float,
    start_time: float,
    swing_duration: float,
    double_support_s: float,
    shift_s: float,
    zmp_inset: float = 0.0,
) -> WalkPattern:
    """The steps and ZMP path (:meth:`WalkPattern.with_zmp_path`) of a walk
    onto ``footholds`` in order, one step each, the first lifting at
    ``start_time + shift_s``, each after a double support of ``double_support_s``.

    Args:
        feet: the two contacts' names -> positions at reset [m], yawed to
            ``heading`` [rad]; the one to its left is the left foot.
        start_time: first ZMP shift starts [s]; swing_duration, double_support_s,
            shift_s: [s] (see :class:`~layered_locomotion.planning.walk_planner_config.WalkPlannerConfig`).
        zmp_inset: ZMP offset from a stance sole's centre towards the midline [m].
    """
    if len(footholds) < 1:
        raise InfeasibleRequestError(f"a walk needs at least one step, got {len(footholds)}")
    left, _ = feet_sides(feet, heading=heading)
    where = {n: np.array(feet[n], float) for n in feet}
    planned = []
    lift = start_time + shift_s
    for foothold in footholds:
        touchdown = lift + swing_duration
        end = np.array(foothold.position, float)
        planned.append(PlannedStep(foothold.contact, lift, touchdown, where[foothold.contact].copy(), end,
                                   float(foothold.yaw)))
        where[foothold.contact] = end
        lift = touchdown + double_support_s
    return WalkPattern(
        steps=tuple(planned),
        zmp_times=np.zeros(0),
        zmp_points=np.zeros((0, 2)),
        heading=float(heading),
        initial_feet={n: np.array(feet[n], float) for n in feet},
        left=left,
        start_time=float(start_time),
        shift_s=float(shift_s),
        zmp_inset=float(zmp_inset),
    ).with_zmp_path()


def commanded_footholds(
    feet: dict[str, np.ndarray],
    *,
    heading: float,
    step_length: float,
    step_yaw: float = 0.0,
    steps: int,
    first_swing: str,
) -> list[Foothold]:
    """Footholds of a walk along an arc from a velocity command.

    The walk's frame starts at the feet's midpoint, along ``heading`` [rad];
    each step moves it ``step_length`` [m] along its chord and turns it
    ``step_yaw`` [rad]. Step ``j`` (from 0) lands its foot, with that foot's
    offset from the midpoint at reset, in the frame after ``j + 1`` such
    moves, the last step in the frame of the step before (the feet end side
    by side): a straight walk puts each step ``step_length`` ahead of the
    other foot.

    Args:
        feet: the two contacts' names -> positions at reset [m].
        steps: number of steps (>= 1). first_swing: ``"left"`` or ``"right"``.
    """
    if steps < 1:
        raise InfeasibleRequestError(f"a walk needs at least one step, got {steps}")
    forward = np.array([np.cos(heading), np.sin(heading), 0.0])
    left, right = feet_sides(feet, heading=heading)
    middle = 0.5 * (feet[left] + feet[right])
    to_heading = yaw_rotation(heading).T
    swinging = [right, left] if first_swing == "right" else [left, right]
    # The turn is added to the straight foothold as an offset that is exactly zero without one
    # (straight walks keep their footholds to the last bit).
    chords = [np.array([np.cos(heading + (i + 0.5) * step_yaw), np.sin(heading + (i + 0.5) * step_yaw), 0.0]) - forward
              for i in range(steps)]
    footholds = []
    for j in range(steps):
        foot = swinging[j % 2]
        frame = j + 1 if j < steps - 1 else j
        advance = frame * step_length
        yaw = heading + frame * step_yaw
        offset = to_heading @ (np.asarray(feet[foot], float) - middle)
        turn = step_length * sum(chords[:frame], np.zeros(3)) + (yaw_rotation(yaw) - yaw_rotation(heading)) @ offset
        footholds.append(Foothold(foot, np.array(feet[foot], float) + advance * forward + turn, yaw))
    return footholds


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
    step_yaw: float = 0.0,
) -> WalkPattern:
    """The steps and ZMP path (:meth:`WalkPattern.with_zmp_path`) of a walk
    along ``heading`` [rad] from a velocity command: straight, or along an
    arc turning ``step_yaw`` [rad] per step (:func:`commanded_footholds`).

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
    footholds = commanded_footholds(
        feet, heading=heading, step_length=step_length, step_yaw=step_yaw, steps=steps, first_swing=first_swing
    )
    return walk_through(
        feet,
        footholds,
        heading=heading,
        start_time=start_time,
        swing_duration=swing_duration,
        double_support_s=double_support_s,
        shift_s=shift_s,
        zmp_inset=zmp_inset,
    )
