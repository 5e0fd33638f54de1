"""The multi-rate scheduler: integer ticks, fixed layer order, zero-order holds."""

from layered_locomotion.scheduler.holds import Held, Hold
from layered_locomotion.scheduler.hooks import LayerStep, StepHook
from layered_locomotion.scheduler.loop import RunResult, Stack, build_layer, build_stack, layer_context

__all__ = ["Held", "Hold", "LayerStep", "RunResult", "Stack", "StepHook", "build_layer", "build_stack", "layer_context"]
