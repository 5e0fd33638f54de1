"""Config of the pass-through controller for the reduced model (light)."""

from __future__ import annotations

from typing import Literal

from layered_locomotion.config.layer import BuildContext, LayerConfig


class PassthroughWbcConfig(LayerConfig):
    """Forwards the MPC's corner forces and footholds to a reduced-model
    simulator; it is the "whole-body" layer of a robot without joints."""

    kind: Literal["passthrough"] = "passthrough"

    def build(self, context: BuildContext):
        from layered_locomotion.wbc.passthrough import PassthroughWbc

        return PassthroughWbc(context)
