"""Config of the reduced centroidal simulator (light)."""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar, Literal

from pydantic import PositiveFloat

from layered_locomotion.config.layer import BuildContext, LayerConfig
from layered_locomotion.exceptions import ConfigError

if TYPE_CHECKING:
    from layered_locomotion.config.stack import StackConfig


class CentroidalSimConfig(LayerConfig):
    """Floating mass with massless feet, integrated exactly between ticks.

    It applies ``scenario.com_force`` and ``scenario.pushes`` (on the CoM: a
    push's ``body`` must be ``None``); payloads, terrain and ground settings
    need a full-body simulator and are refused.

    Attributes:
        fall_height_error: the run counts as a fall when the CoM height leaves
            its initial value by more than this [m].
        max_angular_momentum_per_mass: ... or when ‖h_ang‖ / m exceeds this [m^2/s]
            (the model has diverged).
    """

    kind: Literal["centroidal"] = "centroidal"
    applies_scenario: ClassVar[frozenset[str]] = frozenset({"com_force", "pushes"})
    fall_height_error: PositiveFloat = 0.25
    max_angular_momentum_per_mass: PositiveFloat = 5.0

    def check(self, stack: "StackConfig", *, layer: str) -> None:
        for index, push in enumerate(stack.scenario.pushes):
            if push.body is not None:
                raise ConfigError(
                    "the centroidal simulator pushes the CoM only: body must be null", path=f"scenario.pushes.{index}.body"
                )

    def build(self, context: BuildContext):
        from layered_locomotion.sim.centroidal import CentroidalSimulator

        return CentroidalSimulator(self, context)
