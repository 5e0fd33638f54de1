"""Config of the reduced centroidal simulator (light)."""

from __future__ import annotations

from typing import Literal

from pydantic import PositiveFloat

from layered_locomotion.config.layer import BuildContext, LayerConfig


class CentroidalSimConfig(LayerConfig):
    """Floating mass with massless feet, integrated exactly between ticks.

    Attributes:
        fall_height_error: the run counts as a fall when the CoM height leaves
            its initial value by more than this [m].
        max_angular_momentum_per_mass: ... or when ‖h_ang‖ / m exceeds this [m^2/s]
            (the model has diverged).
    """

    kind: Literal["centroidal"] = "centroidal"
    fall_height_error: PositiveFloat = 0.25
    max_angular_momentum_per_mass: PositiveFloat = 5.0

    def build(self, context: BuildContext):
        from layered_locomotion.sim.centroidal import CentroidalSimulator

        return CentroidalSimulator(self, context)
