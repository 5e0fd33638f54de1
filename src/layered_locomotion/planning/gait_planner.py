"""Periodic-gait planner: contact schedule, Raibert/capture-point footholds on
the terrain (kept off step edges), swing-foot trajectories over the terrain
and a velocity-command CoM reference with a heading."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import robot_corners
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.interfaces.planner import TrajectoryPlanner
from layered_locomotion.messages import GRAVITY, ContactPhase, ContactPlan, PlannerOutput, RobotState
from layered_locomotion.planning.footholds import FootholdSelector
from layered_locomotion.planning.gait import TROT_OFFSETS, PeriodicGait
from layered_locomotion.planning.gait_planner_config import GaitPlannerConfig
from layered_locomotion.planning.swing import SwingTrajectory, swing_path
from layered_locomotion.planning.velocity_reference import HeightProfile, VelocityCommandTrajectory
from layered_locomotion.rotations import yaw_of, yaw_rotation
from layered_locomotion.terrain import TerrainHeight, planner_heights

GAIT_OFFSETS = {"trot": TROT_OFFSETS}


def base_heading(state: RobotState) -> float:
    """Yaw of the floating base from a MuJoCo ``qpos`` (wxyz quaternion) [rad]."""
    if state.qpos is None:
        return 0.0
    w, x, y, z = state.qpos[3:7]
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def mean(values: list[float]) -> float:
    """``float(np.mean(values))`` of a few numbers: numpy sums fewer than
    eight in order (the same rounding), which Python floats do quicker."""
    if len(values) >= 8:
        return float(np.mean(values))
    total = float(values[0])
    for value in values[1:]:
        total += float(value)
    return total / len(values)


def planned_phase(start_time: float, end_time: float, position, rotation: np.ndarray) -> ContactPhase:
    """``ContactPhase(start_time, end_time, position, rotation)`` of values
    the planner made: a stance of its gait (``end_time > start_time`` [s]),
    ``position`` (3,) [m] (copied, read only) and ``rotation`` a read-only
    (3, 3) array the planner keeps unchanged (:meth:`GaitPlanner._rotation`),
    shared rather than copied. The same fields without the message's checks
    and copies, which were a sixth of a call (about ten phases a call)."""
    frozen = np.array(position, dtype=float)
    frozen.setflags(write=False)
    phase = object.__new__(ContactPhase)
    phase.__dict__.update(start_time=start_time, end_time=end_time, position=frozen, rotation=rotation)
    return phase


def planner_terrain(terrain) -> TerrainHeight:
    """Ground heights a planner can know (:func:`~layered_locomotion.terrain.planner_heights`)."""
    return planner_heights(terrain)


MAX_SAG = 0.1
"""Largest shortfall of the CoM height below its reference [m] assumed for the hips."""

SWING_MARGIN = 0.01
"""Least height [m] of a swinging foot's contact point above the ground under it
(on top of the foot's own height above its contact point)."""

KEPT_YAWS = 64
"""Values the planner's per-heading cache holds before it is emptied."""

SWING_SAMPLES = 12
"""Points of a swing's path tested for clearance."""

SWING_RAISES = (0.0, 0.02, 0.04, 0.06, 0.08)
"""Extra apex heights [m] a step-shaped swing tries until its path is clear."""

MIN_PHASE = 0.15
"""Least fraction of a swing its rise or its fall takes."""

STEP_HEIGHT = 0.01
"""A swing whose path crosses ground heights differing by more than this [m]
goes over a step (``step_swing`` shapes it)."""


@dataclass(frozen=True)
class SwingShape:
    """The shape found for one swing (the keyword arguments of its
    :class:`SwingTrajectory` but times and end points) and what it was found for.

    Attributes:
        lift_time: [s]. lift_position: [m]. landing_time: [s]. landing_position: [m].
        options: ``apex``, ``obstacle_height``, speeds and step shape.
    """

    lift_time: float
    lift_position: np.ndarray
    landing_time: float
    landing_position: np.ndarray
    options: dict

    def holds_for(self, lift_time: float, lift_position: np.ndarray, landing: ContactPhase, *, tolerance: float) -> bool:
        """The same lift-off and landing time, the landing point within
        ``tolerance`` [m] (largest coordinate difference)."""
        return (
            lift_time == self.lift_time
            and landing.start_time == self.landing_time
            and lift_position.tolist() == self.lift_position.tolist()
            and max(abs(a - b) for a, b in zip(landing.position.tolist(), self.landing_position.tolist())) <= tolerance
        )

    def build(self, lift_position: np.ndarray, landing: ContactPhase) -> SwingTrajectory:
        """The swing with this shape from ``lift_position`` to ``landing``."""
        return SwingTrajectory(
            start_time=self.lift_time,
            end_time=landing.start_time,
            start=lift_position,
            end=landing.position,
            **self.options,
        )


class GaitPlanner(TrajectoryPlanner):
    """See :class:`GaitPlannerConfig`. Footholds: at the middle of each future
    stance, the foot goes under its hip on the reference trajectory, plus
    ``capture_gain √(h/g) (v_measured − v_command)``, moved off step edges
    (:class:`~layered_locomotion.planning.footholds.FootholdSelector`), at the
    terrain height. A foot on the ground stays where it is measured. The CoM
    reference (:class:`VelocityCommandTrajectory`) carries the commanded
    heading (``heading_at``, ``yaw_rate_at``), which a whole-body controller
    can follow. Its height goes (:class:`HeightProfile`) to ``com_height``
    above the mean height of the feet's current or next placements (one per
    foot: looking further ahead would crouch the hind legs before they step
    down a ledge)."""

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
        self._height: HeightProfile | None = None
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
        self._height = HeightProfile.constant(float(com[2]))
        self._capture_gain = self.config.capture_gain * math.sqrt(self._nominal_height / -GRAVITY[2])
        self._pitch = HeightProfile.constant(0.0)
        front = [n for n in self.corners if self._hips[n][0] > 0.0]
        rear = [n for n in self.corners if self._hips[n][0] <= 0.0]
        self._pitch_pairs = (front, rear) if front and rear else None
        self._pitch_base = (
            float(np.mean([self._hips[n][0] for n in front]) - np.mean([self._hips[n][0] for n in rear]))
            if self._pitch_pairs
            else 1.0
        )
        rules = self.config.footholds
        self.footholds = FootholdSelector(
            self.terrain,
            flat_radius=rules.flat_radius,
            level_tolerance=rules.level_tolerance,
            thigh_length=rules.thigh_length,
            calf_length=rules.calf_length,
            leg_clearance=rules.leg_clearance,
            max_shift=rules.max_shift,
            reuse_tolerance=rules.reuse_tolerance,
        )
        self._lift_off = {n: (0.0, np.array(initial_state.contact_positions[n], float)) for n in self.corners}
        self._swing_shapes: dict[str, SwingShape] = {}
        self._step_shape = self.config.step_swing.model_dump()  # keyword arguments of a step-shaped swing
        self._hip_x = {n: float(self._hips[n][0]) for n in self.corners}
        self._hip_height = rules.hip_height
        # Values that depend on a heading (and the hips, the command): kept
        # per exact heading, so a constant heading computes them once.
        self._per_heading: dict[tuple, object] = {}
        self._path = tuple(float(v) for v in com[:2])  # a point of the commanded path (lateral tracking)
        self._path_time: float | None = None

    def _remember(self, key: tuple, value) -> None:
        """Keep ``value`` under ``key`` in the per-heading cache (emptied when full)."""
        if len(self._per_heading) >= KEPT_YAWS:
            self._per_heading.clear()
        self._per_heading[key] = value

    def _turned_hip(self, name: str, yaw: float) -> tuple[float, float]:
        """``name``'s nominal hip offset turned by ``yaw`` [rad] (x, y) [m],
        kept per (name, yaw) while the hips (set at :meth:`reset`) stand:
        the numbers computing it again gives (under a constant heading the
        same few yaws come back at every call)."""
        key = (name, yaw, math.copysign(1.0, yaw))
        turned = self._per_heading.get(key)
        if turned is None:
            turned = tuple((yaw_rotation(yaw)[:2, :2] @ self._hips[name]).tolist())
            self._remember(key, turned)
        return turned

    def _rotation(self, yaw: float) -> np.ndarray:
        """``yaw_rotation(yaw)``, kept per yaw like :meth:`_turned_hip`
        (read only: a contact phase copies it)."""
        key = ("rotation", yaw, math.copysign(1.0, yaw))
        rotation = self._per_heading.get(key)
        if rotation is None:
            rotation = yaw_rotation(yaw)
            rotation.setflags(write=False)
            self._remember(key, rotation)
        return rotation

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
        current_height, current_rate = self._height.state(time)
        current_pitch, pitch_rate = self._pitch.state(time)

        path_offset = self._path_offset(state, time, heading, command)

        def reference(height: HeightProfile) -> VelocityCommandTrajectory:
            return VelocityCommandTrajectory(
                start_time=time,
                origin=state.centroidal.com_position,
                heading=heading,
                body_velocity=command,
                yaw_rate=yaw_rate,
                height=height,
                path_offset=path_offset,
                path_rate=config.path_gain,
                pitch=pitch,
            )

        pitch = self._pitch

        provisional = reference(HeightProfile.constant(current_height))
        reference_x, reference_y = provisional.horizontal_velocity_xy(time)
        momentum_x, momentum_y = state.centroidal.linear_momentum[:2].tolist()
        measured_x, measured_y = momentum_x / state.mass, momentum_y / state.mass  # state.com_velocity
        gain = self._capture_gain
        capture_x, capture_y = gain * (measured_x - reference_x), gain * (measured_y - reference_y)

        # How far the body is below its reference now (a load the controllers
        # do not know about): the hips will be that much lower at touchdown.
        sag = min(max(current_height - float(state.centroidal.com_position[2]), 0.0), MAX_SAG)
        rules = config.footholds
        heading_error = (
            math.remainder(base_heading(state) - heading, math.tau)
            if rules.measured_heading and state.qpos is not None
            else 0.0
        )
        phases: dict[str, tuple[ContactPhase, ...]] = {}
        swings = {}
        planned_heights, grounds = [], {}
        footholds = self.footholds
        footholds.forget_before(time)
        ground_at = footholds.heights.at
        # Every foot's stances in the horizon, and the reference CoM at
        # mid-stance and at touchdown of every future placement in one call
        # (elementwise: the same numbers as one call per foot).
        windows, future_times = [], []
        for name in self.corners:
            intervals = gait.stance_intervals(name, time, time + config.horizon_s)
            future = [(touchdown, lift_off) for touchdown, lift_off in intervals if touchdown > time]
            windows.append((name, gait.in_stance(name, time), intervals, len(future)))
            future_times.extend([0.5 * (touchdown + lift_off) for touchdown, lift_off in future])
            future_times.extend([touchdown for touchdown, _ in future])
        horizontal = provisional.horizontal_xy(future_times)
        used = 0
        standing_rotation = self._rotation(self.heading(time))
        hip_levels: dict[float, tuple[float, float]] = {}  # touchdown -> height and -sin(pitch) then (:meth:`_hip_at`)
        moved_hips = rules.hip_drop != 0.0 or rules.hip_back != 0.0  # more hips to test than the expected one
        # Bound once: looked up for every placement.
        turned_hip, rotation_of, hip_at, select_at = self._turned_hip, self._rotation, self._hip_at, footholds.select_at
        search_footholds = footholds.enabled
        for name, stance, intervals, count in windows:
            clearance = self._clearance[name]
            if stance:
                self._lift_off[name] = (time, np.array(state.contact_positions[name], float))
            placements = []
            index = used
            used += 2 * count
            for touchdown, lift_off in intervals:
                if touchdown <= time:
                    position = state.contact_positions[name]
                    rotation = standing_rotation
                    if not placements:
                        standing_x, standing_y, standing_z = np.asarray(position, float).tolist()
                        planned_heights.append(standing_z)
                        grounds[name] = ground_at(standing_x, standing_y)
                else:
                    (com_x, com_y), (hip_x, hip_y) = horizontal[index], horizontal[index + count]
                    index += 1
                    yaw = heading + yaw_rate * max(0.5 * (touchdown + lift_off) - time, 0.0)  # provisional.heading_at
                    turned_x, turned_y = turned_hip(name, yaw)
                    x, y = com_x + turned_x + capture_x, com_y + turned_y + capture_y
                    if search_footholds:
                        leg_yaw = yaw + heading_error
                        touchdown_yaw = heading + yaw_rate * max(touchdown - time, 0.0)  # provisional.heading_at
                        hips = hip_at(hip_x, hip_y, name, touchdown, touchdown_yaw, sag, levels=hip_levels)
                        if moved_hips:
                            hips = self._test_hips(hips, leg_yaw)
                        x, y = select_at(
                            name,
                            touchdown,
                            x,
                            y,
                            leg_yaw,
                            foot_height=clearance,
                            hip=hips,
                            latch=not stance and not placements,  # the next foothold of a swinging foot
                        )
                    ground = ground_at(x, y)
                    position = (x, y, ground + clearance)
                    rotation = rotation_of(yaw)
                    if not placements:  # the foot's next placement
                        planned_heights.append(position[2])
                        grounds[name] = ground
                placements.append(planned_phase(touchdown, lift_off, position, rotation))
            phases[name] = tuple(placements)
            if not stance and placements:
                _, lift_position = self._lift_off[name]
                earlier = gait.stance_intervals(name, time - gait.period, time)
                lift_time = max((end for _, end in earlier if end <= time), default=time)
                swings[name] = self._swing_to(name, lift_time, lift_position, placements[0])
        target = mean(planned_heights) + self._nominal_height
        self._height = HeightProfile(
            start_time=time, height=current_height, velocity=current_rate, target=target, settle_s=config.height_blend_s
        )
        self._pitch = pitch = HeightProfile(
            start_time=time,
            height=current_pitch,
            velocity=pitch_rate,
            target=self._pitch_target(grounds),
            settle_s=config.height_blend_s,
        )
        return PlannerOutput(
            tick=tick,
            contact_plan=ContactPlan(phases=phases, corners=self.corners),
            com_trajectory=reference(self._height),
            swing_trajectories=swings,
        )

    def _path_offset(self, state: RobotState, time: float, heading: float, command) -> np.ndarray | None:
        """Lateral offset [m] from the measured CoM to the commanded path (the
        commanded velocity integrated since the start), at most ``path_leash``;
        the path keeps no error along the heading (speed is not made up)."""
        if self.config.path_gain <= 0:
            return None
        com_x, com_y = state.centroidal.com_position[:2].tolist()
        path_x, path_y = self._path
        if self._path_time is not None:
            velocity_x, velocity_y = self._path_velocity(heading, command)
            elapsed = time - self._path_time
            path_x, path_y = path_x + velocity_x * elapsed, path_y + velocity_y * elapsed
        self._path_time = time
        normal, (normal_x, normal_y) = self._normal(heading)
        leash = self.config.path_leash
        # numpy's dot (not two products and a sum): the same rounding as ever.
        lateral = min(max(float(np.array([path_x - com_x, path_y - com_y]) @ normal), -leash), leash)
        offset_x, offset_y = lateral * normal_x, lateral * normal_y
        self._path = (com_x + offset_x, com_y + offset_y)
        return np.array([offset_x, offset_y])

    def _path_velocity(self, heading: float, command: tuple[float, float]) -> tuple[float, float]:
        """The commanded velocity in the world [m/s] (x, y), kept per heading
        and command (``yaw_rotation(heading)[:2, :2] @ command``)."""
        key = ("path", heading, math.copysign(1.0, heading), *command)
        velocity = self._per_heading.get(key)
        if velocity is None:
            velocity = tuple((yaw_rotation(heading)[:2, :2] @ np.asarray(command, float)).tolist())
            self._remember(key, velocity)
        return velocity

    def _normal(self, heading: float) -> tuple[np.ndarray, tuple[float, float]]:
        """The unit vector left of ``heading`` (x, y), as an array and as two
        floats, kept per heading."""
        key = ("normal", heading, math.copysign(1.0, heading))
        normal = self._per_heading.get(key)
        if normal is None:
            vector = np.array([-math.sin(heading), math.cos(heading)])
            vector.setflags(write=False)
            normal = (vector, tuple(vector.tolist()))
            self._remember(key, normal)
        return normal

    def _pitch_target(self, grounds: dict[str, float]) -> float:
        """``pitch_gain`` times the ground's slope from the rear to the front
        feet's placements [rad], positive nose down."""
        if self.config.pitch_gain == 0.0 or self._pitch_pairs is None or len(grounds) < len(self.corners):
            return 0.0
        front, rear = self._pitch_pairs
        drop = mean([grounds[n] for n in rear]) - mean([grounds[n] for n in front])
        return self.config.pitch_gain * math.atan2(drop, self._pitch_base)

    def _hip_at(
        self,
        com_x: float,
        com_y: float,
        name: str,
        time: float,
        yaw: float,
        sag: float = 0.0,
        *,
        levels: dict[float, tuple[float, float]] | None = None,
    ) -> tuple[float, float, float]:
        """Where ``name``'s hip will be at ``time`` [m]: above its nominal foot
        position (the stance at reset) turned by ``yaw`` (the reference
        heading then [rad]) relative to the reference CoM (``com_x``,
        ``com_y``) then, ``footholds.hip_height`` above the current height
        profile at ``time`` (the body rises or comes down with the steps) less
        ``sag`` (how far the measured CoM is below its reference now).
        ``levels``: the profiles' height and pitch per time, filled and reused
        within one planner call (feet touching down together), as
        (height, −sin pitch)."""
        turned_x, turned_y = self._turned_hip(name, yaw)
        kept = None if levels is None else levels.get(time)
        if kept is None:
            # The previous call's profiles, not replaced yet: the height and
            # the pitch's negated sine.
            kept = self._height.state(time)[0], -math.sin(self._pitch.state(time)[0])
            if levels is not None:
                levels[time] = kept
        height, tilt_per_x = kept
        tilt = tilt_per_x * self._hip_x[name]  # nose down: front hips lower
        return com_x + turned_x, com_y + turned_y, height - sag + tilt + self._hip_height

    def _test_hips(self, hip: tuple[float, float, float], heading: float) -> tuple[float, ...]:
        """The hip positions the foothold's leg test is made from [m], flat:
        the expected ``hip`` (x, y, z), and with ``hip_drop`` or ``hip_back``
        also one lower and further back along ``heading`` (6 numbers)."""
        rules = self.config.footholds
        if rules.hip_drop == 0.0 and rules.hip_back == 0.0:
            return hip
        x, y, z = hip
        return (x, y, z, x - rules.hip_back * math.cos(heading), y - rules.hip_back * math.sin(heading), z - rules.hip_drop)

    def _swing_to(
        self, name: str, lift_time: float, lift_position: np.ndarray, landing: ContactPhase
    ) -> SwingTrajectory:
        """``name``'s swing from its lift-off to ``landing``: :meth:`_swing`
        made clear of the ground by :meth:`_clear_swing`. The shape found is
        kept for the swing (:class:`SwingShape`) and reused while the landing
        point stays within ``footholds.reuse_tolerance`` of the one it was
        found for."""
        kept = self._swing_shapes.get(name)
        tolerance = self.config.footholds.reuse_tolerance
        if kept is not None and kept.holds_for(lift_time, lift_position, landing, tolerance=tolerance):
            return kept.build(lift_position, landing)
        options = self._plain_swing_options(name, lift_position, landing)
        swing = SwingTrajectory(
            start_time=lift_time, end_time=landing.start_time, start=lift_position, end=landing.position, **options
        )
        own = options
        if self.footholds.enabled:
            options = self._clear_swing_options(name, swing, own)
        self._swing_shapes[name] = SwingShape(
            lift_time=lift_time,
            lift_position=np.array(lift_position, float),
            landing_time=landing.start_time,
            landing_position=np.array(landing.position, float),
            options=options,
        )
        if options is own:
            return swing
        return SwingTrajectory(
            start_time=lift_time, end_time=landing.start_time, start=lift_position, end=landing.position, **options
        )

    def _swing(self, name: str, lift_time: float, lift_position: np.ndarray, landing: ContactPhase) -> SwingTrajectory:
        """Swing from the lift-off point to the next foothold, clearing the
        highest ground under the foot's path and under the shin behind it by
        the apex; over a step, the foot rises before it moves."""
        return SwingTrajectory(
            start_time=lift_time,
            end_time=landing.start_time,
            start=lift_position,
            end=landing.position,
            **self._plain_swing_options(name, lift_position, landing),
        )

    def _plain_swing_options(self, name: str, lift_position: np.ndarray, landing: ContactPhase) -> dict:
        """:meth:`_swing`'s keyword arguments of :class:`SwingTrajectory` but times and end points."""
        config = self.config
        rules = config.footholds
        heading = yaw_of(landing.rotation)
        # The foot's path, and behind it where the shin passes (knees backwards).
        highest, lowest = self.footholds.path_height(
            lift_position, landing.position, heading, behind=0.5 * rules.calf_length
        )
        crosses_step = highest - lowest > STEP_HEIGHT
        return dict(
            apex=config.swing_apex,
            obstacle_height=highest + self._clearance[name],
            lift_velocity=config.swing_lift_velocity,
            touchdown_velocity=config.swing_touchdown_velocity,
            **(self._step_shape if crosses_step else {}),
        )

    def _clear_swing(self, name: str, swing: SwingTrajectory) -> SwingTrajectory:
        """``swing``, or a more step-like or higher one, whose whole path keeps
        the foot above the ground under it: as high as at the nearer end over
        that end's level, and its standing height plus ``SWING_MARGIN`` over
        any other (a step's riser or edge). The first of
        :meth:`_swing_variants` that does, else the one clear at the most
        points of its path. (The calf is kept off edges by the footholds' leg
        test and the pitch; a higher swing only lengthens a step-down.)"""
        options = self._clear_swing_options(name, swing, None)
        if options is None:
            return swing
        return SwingTrajectory(
            start_time=swing.start_time, end_time=swing.end_time, start=swing.start, end=swing.end, **options
        )

    def _clear_swing_options(self, name: str, swing: SwingTrajectory, own: dict | None) -> dict | None:
        """The keyword arguments of :meth:`_clear_swing`'s choice for ``swing``
        (``own``: those ``swing`` was built with, returned when it is chosen)."""
        if own is not None and self._plain_swing_clear(swing, own):
            return own
        foot_height = self._clearance[name]
        ends = [self.footholds.heights.at(float(p[0]), float(p[1])) for p in (swing.start, swing.end)]
        best, best_count = own, -1
        for shape, raise_by in self._swing_variants(swing):
            if shape is None:
                options, candidate = own, swing
            else:
                options = dict(
                    apex=self.config.swing_apex + raise_by,
                    obstacle_height=swing.top - self.config.swing_apex,
                    lift_velocity=self.config.swing_lift_velocity,
                    touchdown_velocity=self.config.swing_touchdown_velocity,
                    **shape,
                )
                candidate = SwingTrajectory(
                    start_time=swing.start_time, end_time=swing.end_time, start=swing.start, end=swing.end, **options
                )
            times, points = swing_path(candidate, samples=SWING_SAMPLES)
            ground = self.footholds.heights(points[:, 0], points[:, 1])
            # Over the level of the nearer end the foot may be as low as it is
            # there (lift-off is measured); over other ground, above it.
            first_half = times < 0.5 * (swing.start_time + swing.end_time)
            other = np.abs(ground - np.where(first_half, ends[0], ends[1])) > self.config.footholds.level_tolerance
            lowest = np.where(first_half, swing.start[2], swing.end[2]) - 1e-6
            clear = points[:, 2] >= np.where(other, ground + foot_height + SWING_MARGIN, lowest)
            count = int(np.count_nonzero(clear))
            if count == len(times):
                return options
            if count > best_count:
                best, best_count = options, count
        return best

    def _plain_swing_clear(self, swing: SwingTrajectory, options: dict) -> bool:
        """``True`` when ``swing``, built with ``options``, is sure to pass
        :meth:`_clear_swing_options`'s test as its first variant (which then
        chooses it), without sampling it: a plain swing (rise and fall half
        the swing each, no speed at either end: its height rises from the
        lift-off's and falls to the touchdown's monotonically) between ends
        less than ``STEP_HEIGHT`` apart in height, over ground of one level
        (:meth:`GroundHeights.uniform`) on the rectangle spanned by its ends,
        which holds its whole path (the horizontal blend goes from one end to
        the other). ``False`` when that does not settle it."""
        if (
            "rise_fraction" in options
            or options.get("lift_velocity", 0.0) != 0.0
            or options.get("touchdown_velocity", 0.0) != 0.0
            or abs(float(swing.end[2] - swing.start[2])) > STEP_HEIGHT
        ):
            return False
        (start_x, start_y), (end_x, end_y) = swing.start[:2].tolist(), swing.end[:2].tolist()
        return self.footholds.heights.uniform_on(min(start_x, end_x), min(start_y, end_y), max(start_x, end_x), max(start_y, end_y))

    def _swing_variants(self, swing: SwingTrajectory):
        """(shape or ``None`` for ``swing``'s own, extra apex [m]) to try in
        order: between levels first :meth:`_level_change_shape`, then the
        swing's own, the step shape and higher step shapes."""
        if abs(float(swing.end[2] - swing.start[2])) > STEP_HEIGHT:
            yield self._level_change_shape(swing), 0.0
        yield None, 0.0
        for raise_by in SWING_RAISES:
            yield self._step_shape, raise_by

    def _level_change_shape(self, swing: SwingTrajectory) -> dict[str, float]:
        """The step shape with its rise and fall times in proportion to the
        heights the foot rises and falls (``step_swing``'s total), and its
        horizontal move starting and ending as far into them: stepping down
        a step, the foot rises by the apex quickly and comes down the apex
        and the step slowly (a quick fall over that height slams the foot,
        and its calf, into the lower step)."""
        step = self.config.step_swing
        up, down = float(swing.top - swing.start[2]), float(swing.top - swing.end[2])
        budget = step.rise_fraction + step.fall_fraction
        rise = min(max(budget * up / (up + down), MIN_PHASE), budget - MIN_PHASE)
        fall = budget - rise
        return {
            "rise_fraction": rise,
            "fall_fraction": fall,
            "move_start": rise * step.move_start / step.rise_fraction,
            "move_end": 1.0 - fall * (1.0 - step.move_end) / step.fall_fraction,
        }
