"""Config of the periodic-gait planner for legged robots (light)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat, model_validator

from layered_locomotion.config.layer import BuildContext, LayerConfig, StrictModel


class FootholdRulesConfig(StrictModel):
    """Keep footholds off step edges (``planning/footholds.py``); used only on
    terrain the planner knows (flat ground skips every test).

    Attributes:
        flat_radius: the ground must be level within this radius of a foothold [m].
        level_tolerance: allowed height difference within ``flat_radius`` [m].
        thigh_length, calf_length: leg links [m] (Aliengo's: 0.25, 0.25; 0
            disables the leg test). At touchdown the leg, knee backwards, must
            reach the foothold from the hip's reference position with the
            ground ``leg_clearance`` below it.
        hip_height: hip (thigh joint) height above the CoM [m] (Aliengo: 0.014).
        hip_drop, hip_back: the leg test is made from the expected hip and
            also from a hip this much lower and this much further back along
            the heading [m] (the body sags under a load and lags its
            reference; a calf of a leg reaching forward then comes down on the
            edge behind its foot); 0, 0: the expected hip only.
        measured_heading: the leg test's vertical plane (and a foothold's
            shift off an edge) follows the measured base heading plus the
            commanded turn until the foothold, not the commanded heading alone.

            Measured on Table I's 5-trial stairs grid (seed 0, both variants,
            30 trials): with the defaults 18 trials ran without a fall and 18
            crossed the pyramid (17 and 18 with ``reuse_tolerance=0``); with
            ``hip_drop=0.03, hip_back=0.08, measured_heading=true`` 20 and
            18, the main demo's mean CoM-z error then 6.6 mm against 5.8 mm;
            ``measured_heading`` alone falls on the 12 cm pyramid of
            tests/test_stairs.py.
        leg_clearance: margin between the leg's links and the ground [m]
            (includes the links' half thickness).
        max_shift: largest move of a foothold off an edge [m] (0: footholds never move).
        reuse_tolerance: a future placement's foothold is searched once and
            its shift off the nominal point kept while the nominal point and
            the hip at touchdown stay within this [m] of where they were for
            the search, and the heading within this [rad]; beyond, the search
            is made again (0: a search at every planner call).
    """

    flat_radius: NonNegativeFloat = 0.06
    level_tolerance: NonNegativeFloat = 0.01
    thigh_length: NonNegativeFloat = 0.25
    calf_length: NonNegativeFloat = 0.25
    hip_height: float = 0.014
    hip_drop: NonNegativeFloat = 0.0
    hip_back: NonNegativeFloat = 0.0
    measured_heading: bool = False
    leg_clearance: NonNegativeFloat = 0.04
    max_shift: NonNegativeFloat = 0.15
    reuse_tolerance: NonNegativeFloat = 0.005


class StepSwingConfig(StrictModel):
    """Shape of a swing whose path crosses a step edge (fractions of the swing;
    see :class:`~layered_locomotion.planning.swing.SwingTrajectory`): the foot
    rises to its top during the first ``rise_fraction``, moves horizontally
    between ``move_start`` and ``move_end`` and comes down during the last
    ``fall_fraction``, so it is high while it passes the edge.
    """

    rise_fraction: float = Field(0.4, gt=0.0, le=1.0)
    fall_fraction: float = Field(0.45, gt=0.0, le=1.0)
    move_start: float = Field(0.1, ge=0.0, lt=1.0)
    move_end: float = Field(0.75, gt=0.0, le=1.0)

    @model_validator(mode="after")
    def _check(self) -> "StepSwingConfig":
        if self.rise_fraction + self.fall_fraction > 1.0:
            raise ValueError("rise_fraction + fall_fraction must not exceed 1")
        if not self.move_start < self.move_end:
            raise ValueError("move_start must be before move_end")
        return self


class GaitPlannerConfig(LayerConfig):
    """Periodic gait driven by a velocity command.

    Attributes:
        gait: phase pattern (``trot``: diagonal pairs half a cycle apart).
        frequency: gait frequency [Hz].
        duty_factor: fraction of a cycle each foot is on the ground.
        start_time: the robot stands until then [s].
        forward_speed, lateral_speed: commanded body-frame velocity [m/s].
        yaw_rate: commanded turning rate [rad/s].
        com_height: CoM height above the mean height of the feet's current or next
            placements [m]; ``None``
            keeps the initial one.
        swing_apex: foot clearance above the higher end of a swing, or above
            the highest ground along its path (plus the foot's height) [m].
        swing_lift_velocity: upward foot speed at lift-off [m/s] (0: the
            swing starts at rest).
        swing_touchdown_velocity: downward foot speed at touchdown [m/s] (0:
            the foot arrives at rest).
        step_swing: the swing's shape when its path crosses a step edge.
        capture_gain: gain of the capture-point term ``√(h/g) (v − v_cmd)`` of
            the foothold heuristic (0: pure Raibert).
        horizon_s: how far ahead footholds are planned [s] (at least the MPC horizon).
        height_blend_s: settling time of the CoM height towards a new target
            [s] (critically damped, 91 % after it).
        footholds: rules keeping footholds off step edges.
        path_gain: rate [1/s] at which the CoM reference returns sideways to
            the commanded path (the commanded velocity integrated from the
            start), so a lateral velocity error does not accumulate into a
            drift; 0: the reference starts from the measured CoM at each call
            with no memory of the path.
        path_leash: largest lateral distance to the path kept [m]; beyond it
            the path is moved towards the robot (after a push, say).
        pitch_gain: the base pitch reference follows this fraction of the
            ground's slope between the front and the rear feet's current or
            next placements (on stairs the hind hips are then not lower than
            the front ones relative to their ground); 0: always level. Reaches
            the whole-body controller through ``pitch_at`` of the CoM reference.
            The whole slope by default (the hips then keep their height above
            their feet's ground): with a level body, or half the slope, a hind
            calf of Aliengo hits the edge of a step's platform as its foot steps
            down ahead of its hip.
    """

    kind: Literal["gait"] = "gait"
    gait: Literal["trot"] = "trot"
    frequency: PositiveFloat = 2.0
    duty_factor: float = Field(0.6, gt=0.0, lt=1.0)
    start_time: NonNegativeFloat = 0.5
    forward_speed: float = 0.0
    lateral_speed: float = 0.0
    yaw_rate: float = 0.0
    com_height: PositiveFloat | None = None
    swing_apex: NonNegativeFloat = 0.08
    swing_lift_velocity: NonNegativeFloat = 0.0
    swing_touchdown_velocity: NonNegativeFloat = 0.0
    step_swing: StepSwingConfig = Field(default_factory=lambda: StepSwingConfig())
    capture_gain: NonNegativeFloat = 1.0
    horizon_s: PositiveFloat = 1.0
    height_blend_s: PositiveFloat = 0.5
    footholds: FootholdRulesConfig = Field(default_factory=FootholdRulesConfig)
    path_gain: NonNegativeFloat = 0.0
    path_leash: PositiveFloat = 0.2
    pitch_gain: float = Field(1.0, ge=0.0, le=1.0)

    def build(self, context: BuildContext):
        from layered_locomotion.planning.gait_planner import GaitPlanner

        return GaitPlanner(self, context)
