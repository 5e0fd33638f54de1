"""Config of the footstep-list planner (light)."""

from __future__ import annotations

from typing import Literal

from pydantic import PositiveFloat

from layered_locomotion.config.layer import BuildContext, LayerConfig


class FootstepPlannerConfig(LayerConfig):
    """Contact sequence from a footstep list, CoM reference as a quintic spline.

    Attributes:
        footsteps: path of a footstep YAML file, or ``builtin:NAME`` for one
            shipped with the package (``builtin:fig1``).
        com_height: CoM height above the mean contact height [m].
        interior: waypoint velocities of the spline, ``stop`` (zero) or ``smooth``.
        final_hold_s: length assumed for an open final support interval [s]
            (its middle is the last waypoint).
    """

    kind: Literal["footsteps"] = "footsteps"
    footsteps: str = "builtin:fig1"
    com_height: PositiveFloat = 0.53
    interior: Literal["stop", "smooth"] = "stop"
    final_hold_s: PositiveFloat = 1.0

    def build(self, context: BuildContext):
        from layered_locomotion.planning.footstep_planner import FootstepPlanner

        return FootstepPlanner(self, context)
