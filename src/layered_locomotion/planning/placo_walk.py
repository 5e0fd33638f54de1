"""The walk planner with the CoM reference of placo's walk pattern generator."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import placo

from layered_locomotion.exceptions import SolverError
from layered_locomotion.messages import GRAVITY, CentroidalReference, ComTrajectory
from layered_locomotion.planning.lipm import HeadingPath, level_reference
from layered_locomotion.planning.placo_walk_config import PlacoWalkPlannerConfig
from layered_locomotion.planning.walk_pattern import WalkPattern
from layered_locomotion.planning.walk_planner import WalkPlanner
from layered_locomotion.rotations import yaw_rotation

# placo's WalkPatternGenerator holds a HumanoidRobot but plans from the supports
# alone; its constructor needs these frames, so a placeholder of massless-ish
# links stands in for the robot (whose model the stack already has).
_PLACEHOLDER_LINKS = ("left_foot", "right_foot", "left_hip_yaw", "head_base", "head_pitch", "camera")
_PLACEHOLDER_URDF = (
    '<robot name="placo_walk_placeholder">'
    '<link name="trunk"><inertial><mass value="1"/>'
    '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    + "".join(
        f'<link name="{name}"/><joint name="{name}_fixed" type="fixed"><parent link="trunk"/>'
        f'<child link="{name}"/><origin xyz="0 {y} 0"/></joint>'
        for name, y in zip(_PLACEHOLDER_LINKS, (0.1, -0.1, 0.1, 0.0, 0.0, 0.0))
    )
    + "</robot>"
)


class PlacoComTrajectory(ComTrajectory):
    """A CoM reference with piecewise constant jerk (placo's pendulum) held
    as numbers: on knot interval ``i`` (``knots[i] <= t < knots[i + 1]``,
    ``τ = t − knots[i]``) the horizontal CoM is
    ``p_i + v_i τ + a_i τ²/2 + j_i τ³/6``; before the first knot the CoM rests
    at ``p_0``, after the last at its end (velocity and acceleration zero).
    The height is constant.

    Args:
        knots: [s], (m + 1,), increasing.
        position, velocity, acceleration: at each interval's start [m, m/s,
            m/s²], (m, 2). jerk: on each interval [m/s³], (m, 2).
        height: CoM height [m] (world z). omega: the pendulum's √(g/h) [1/s].
        heading: the base heading over time.
    """

    def __init__(self, *, knots: np.ndarray, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray,
                 jerk: np.ndarray, height: float, omega: float, heading: HeadingPath) -> None:
        self.knots = np.asarray(knots, float)
        self._state = tuple(np.asarray(a, float) for a in (position, velocity, acceleration, jerk))
        self.height = float(height)
        self.omega = float(omega)
        self._heading = heading
        p, v, a, j = (x[-1] for x in self._state)
        tau = self.knots[-1] - self.knots[-2]
        self.final = p + v * tau + a * tau**2 / 2 + j * tau**3 / 6

    @classmethod
    def from_placo(cls, trajectory, knots: np.ndarray, *, height: float, omega: float,
                   heading: HeadingPath) -> "PlacoComTrajectory":
        """Read a placo walk trajectory at its pendulum ``knots`` [s]: the state
        at each interval's start, the (constant) jerk at its middle."""
        starts, middles = knots[:-1], 0.5 * (knots[:-1] + knots[1:])
        position = np.array([trajectory.get_p_world_CoM(t)[:2] for t in starts])
        velocity = np.array([trajectory.get_v_world_CoM(t)[:2] for t in starts])
        acceleration = np.array([trajectory.get_a_world_CoM(t)[:2] for t in starts])
        jerk = np.array([trajectory.get_j_world_CoM(t)[:2] for t in middles])
        return cls(knots=knots, position=position, velocity=velocity, acceleration=acceleration, jerk=jerk,
                   height=height, omega=omega, heading=heading)

    def horizontal(self, times: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position [m], velocity [m/s] and acceleration [m/s²] in the plane at ``times`` [s], (n, 2) each."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        p, v, a, j = self._state
        index = np.clip(np.searchsorted(self.knots, times, side="right") - 1, 0, len(p) - 1)
        tau = np.clip(times - self.knots[index], 0.0, None)[:, None]
        position = p[index] + v[index] * tau + a[index] * tau**2 / 2 + j[index] * tau**3 / 6
        velocity = v[index] + a[index] * tau + j[index] * tau**2 / 2
        acceleration = a[index] + j[index] * tau
        outside = (times < self.knots[0]) | (times >= self.knots[-1])
        position[times >= self.knots[-1]] = self.final
        velocity[outside] = 0.0
        acceleration[outside] = 0.0
        return position, velocity, acceleration

    def zmp(self, times: Sequence[float] | np.ndarray) -> np.ndarray:
        """The pendulum's ZMP ``x − ẍ/ω²`` [m] at ``times`` [s], (n, 2)."""
        position, _, acceleration = self.horizontal(times)
        return position - acceleration / self.omega**2

    def sample(self, times: Sequence[float] | np.ndarray) -> CentroidalReference:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        return level_reference(times, *self.horizontal(times), height=self.height)

    def heading_at(self, time: float) -> float:
        return self._heading.heading_at(time)

    def yaw_rate_at(self, time: float) -> float:
        return self._heading.yaw_rate_at(time)


def sole_rectangle(corners: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], float, float]:
    """Each sole's centre in its contact frame [m] (the corners' mean, (3,)),
    and the length and width [m] of the rectangle about it that every foot's
    corners contain (each side through the nearest corner)."""
    centres = {n: np.mean(c, axis=0) for n, c in corners.items()}
    length = 2.0 * min(float(np.min(np.abs(c[:, 0] - centres[n][0]))) for n, c in corners.items())
    width = 2.0 * min(float(np.min(np.abs(c[:, 1] - centres[n][1]))) for n, c in corners.items())
    return centres, length, width


class PlacoWalkPlanner(WalkPlanner):
    """See :class:`PlacoWalkPlannerConfig`. The footsteps, contact plan,
    swings and heading are the ``walk`` planner's; the CoM reference is planned
    at reset by placo's ``WalkPatternGenerator`` over the same supports and
    timings (the walk's start, ``shift_s`` double supports at both ends,
    ``swing_duration`` single and ``double_support_s`` double supports; but
    for the knot of lead in :meth:`parameters`), each sole a rectangle of the
    robot's corners (:func:`sole_rectangle`)."""

    config: PlacoWalkPlannerConfig

    def parameters(self, *, height: float) -> placo.HumanoidParameters:
        """placo's parameters of this walk; ``height``: CoM above the feet [m].

        placo keeps the ZMP in the support polygon at a support's knots after
        its first, so over the first knot of a single support the ZMP is still
        on its way from between the feet. placo's single supports therefore
        start one knot before lift-off, while both feet are still down: the
        ZMP is on the stance sole when the foot lifts. Touchdowns and the walk's
        start are the walk's; the final double support ends a knot earlier."""
        config = self.config
        _, length, width = sole_rectangle(self.corners)
        knot = config.knot_dt
        single = config.swing_duration + knot
        parameters = placo.HumanoidParameters()
        parameters.single_support_duration = single
        parameters.single_support_timesteps = config.single_support_timesteps + 1
        parameters.double_support_ratio = (config.double_support_s - knot) / single
        parameters.startend_double_support_ratio = (config.shift_s - knot) / single
        parameters.walk_com_height = height
        parameters.foot_length, parameters.foot_width = length, width
        parameters.zmp_margin = config.zmp_margin
        parameters.zmp_reference_weight = config.zmp_reference_weight
        parameters.foot_zmp_target_x = 0.0
        parameters.foot_zmp_target_y = -config.zmp_inset  # placo's is outwards
        return parameters

    def supports(self, pattern: WalkPattern, parameters: placo.HumanoidParameters) -> list:
        """placo's supports of ``pattern``: the feet at reset (the first
        swinging foot first), then each step's landing, each footstep at its
        sole's centre."""
        centres, _, _ = sole_rectangle(self.corners)
        first = pattern.steps[0].contact
        other = next(n for n in pattern.initial_feet if n != first)

        def footstep(name: str, position: np.ndarray, yaw: float):
            step = placo.Footstep(parameters.foot_width, parameters.foot_length)
            step.side = placo.HumanoidRobot_Side.left if name == pattern.left else placo.HumanoidRobot_Side.right
            frame = np.eye(4)
            frame[:3, :3] = yaw_rotation(yaw)
            frame[:3, 3] = position + yaw_rotation(yaw) @ centres[name]
            step.frame = frame
            return step

        footsteps = [footstep(n, pattern.initial_feet[n], pattern.heading) for n in (first, other)]
        footsteps += [footstep(s.contact, s.end, s.yaw) for s in pattern.steps]
        return placo.FootstepsPlanner.make_supports(footsteps, pattern.start_time, True,
                                                    parameters.has_double_support(), True)

    def _com_reference(self, com: np.ndarray, *, height: float) -> PlacoComTrajectory:
        parameters = self.parameters(height=height)
        generator = placo.WalkPatternGenerator(placo.HumanoidRobot("", 0, _PLACEHOLDER_URDF), parameters)
        supports = self.supports(self.pattern, parameters)
        try:
            trajectory = generator.plan(supports, np.array(com, float), self.pattern.start_time)
        except RuntimeError as error:
            raise SolverError("placo's walk pattern generator found no CoM trajectory", problem="placo_walk",
                              status=str(error)) from None
        self.placo_plan = trajectory  # placo's own, for inspection (the reference holds numbers only)
        knots = [self.pattern.start_time]
        for support in supports:
            count = generator.support_default_timesteps(support)
            duration, begin = generator.support_default_duration(support), knots[-1]
            knots.extend([begin + duration * (k + 1) / count for k in range(count)])
        return PlacoComTrajectory.from_placo(
            trajectory, np.array(knots), height=float(com[2]), omega=float(np.sqrt(-GRAVITY[2] / height)),
            heading=self.pattern.heading_path(),
        )
