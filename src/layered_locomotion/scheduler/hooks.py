"""Step hooks: code the tick loop calls around every layer call.

A hook observes the run (a logger) or acts on it (a disturbance, a fault):
it may replace the command the simulator receives, replace what the
controllers measure, or make a controller call fail. The loop calls, in
this order (each method on every hook, in the stack's hook order):

1. ``after_reset(step)`` once, after the simulator's reset and before the
   layers' resets (``step.layer == "sim"``, ``step.tick == 0``);
2. each tick ``k``, for each layer that fires, in the layer order
   planner -> MPC -> WBC -> sim: ``before_layer(step)``, the layer's call
   (unless a hook skipped it), ``after_layer(step)``. A layer fires when
   ``k`` is a multiple of its period and its inputs have arrived (the MPC
   needs a plan, the WBC a plan and an MPC solution; the sim always fires
   on its period);
3. ``after_tick(tick=k, time=t)`` at the end of every tick that ran,
   including one where the run stops because the robot fell;
4. ``after_run()`` once, when the loop has ended (also after an error).

:meth:`StepHook.extra_delay_ticks` is asked once, before the first tick:
ticks added to a layer's ``schedule.delay_ticks`` (e.g. an injected latency).

Hooks run in the loop's process: with a layer in ``schedule.parallel`` its
``after_layer`` follows the submission to the worker (``output`` is ``None``;
the output arrives through the hold ``delay_ticks`` later).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from layered_locomotion.exceptions import ConfigError
from layered_locomotion.messages import MpcSolution, PlannerOutput, RobotState, WbcCommand


@dataclass
class LayerStep:
    """One firing of a layer, as the hooks see it (hooks may set the fields
    marked settable).

    Attributes:
        layer: ``"planner"``, ``"mpc"``, ``"wbc"`` or ``"sim"``.
        tick: the tick.
        time: ``tick * base_dt`` [s].
        measurement: the state the controllers see. For the controllers, their
            input; after the simulator's step (and in ``after_reset``) the new
            measurement, settable: the later controller calls get it.
        measurement_held: settable with ``measurement`` by a hook that replaced
            the measurement by an earlier one (a dropped sample); the
            controller calls that use it are counted in
            ``RunResult.held_measurements``.
        plan: the held planner output visible at this tick (``None`` before the first).
        mpc: the held MPC solution visible at this tick (``None`` before the first).
        command: simulator: the command it receives; settable in ``before_layer``.
        state: simulator, in ``after_layer`` and ``after_reset``: the true state.
        output: in ``after_layer``: what the layer returned (``None`` when it
            was skipped, raised a solver error, or runs in a worker).
        skipped: the call was skipped by :meth:`skip`.
    """

    layer: str
    tick: int
    time: float
    measurement: RobotState
    plan: PlannerOutput | None = None
    mpc: MpcSolution | None = None
    command: WbcCommand | None = None
    state: RobotState | None = None
    output: Any = None
    measurement_held: bool = False
    skipped: bool = False

    def skip(self) -> None:
        """Do not call the layer this time (from ``before_layer``): an injected
        failure. Its held output stays in use, as after a solver failure, and the
        skip is counted in ``RunResult.fallbacks`` and ``RunResult.injected_failures``.

        Raises:
            ConfigError: on the simulator (time would stop).
        """
        if self.layer == "sim":
            raise ConfigError("a step hook cannot skip the simulator's step", path="hooks")
        self.skipped = True


class StepHook:
    """Base class of step hooks; every method does nothing. Override the ones
    you need (see the module docstring for when each is called)."""

    def extra_delay_ticks(self, layer: str) -> int:
        """Ticks added to ``layer``'s output delay for the run (default 0)."""
        return 0

    def after_reset(self, step: LayerStep) -> None:
        """After the simulator's reset: ``step.state`` is the initial state."""

    def before_layer(self, step: LayerStep) -> None:
        """Before ``step.layer`` is called at ``step.tick``."""

    def after_layer(self, step: LayerStep) -> None:
        """After ``step.layer`` was called (or skipped) at ``step.tick``."""

    def after_tick(self, *, tick: int, time: float) -> None:
        """At the end of tick ``tick`` (``time`` [s])."""

    def after_run(self) -> None:
        """Once, when the loop has ended."""
