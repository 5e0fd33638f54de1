"""Fault injection around the layer calls, and the last-finite-measurement hold.

The injector is a step hook (:mod:`~layered_locomotion.scheduler.hooks`), the
first of every run: it skips the controller calls that fail, replaces the
measurement after each simulator step and adds the MPC latency to its delay.
Everything here happens in the scheduler, generically: the layers are not told
that a call "failed" or that a measurement was corrupted, exactly as on a
robot. Draws come from generators of their own, seeded from ``schedule.seed``
(one stream per fault kind, so enabling one fault leaves the others' draws and
the layers' generator unchanged).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from layered_locomotion.config.scenario import FaultsConfig
from layered_locomotion.messages import CentroidalState, RobotState
from layered_locomotion.scheduler.hooks import LayerStep, StepHook

FAULT_STREAM = 0xFA17
"""Mixed into ``schedule.seed`` to seed the fault generators (not the layers' one)."""

_KINDS = ("mpc_failure", "wbc_failure", "measurement_nan", "measurement_noise")


def state_is_finite(state: RobotState) -> bool:
    """Whether every number of a measurement is finite."""
    c = state.centroidal
    arrays = [c.com_position, c.linear_momentum, c.angular_momentum, *state.contact_positions.values()]
    arrays += [a for a in (state.qpos, state.qvel) if a is not None]
    # One pass over all of them: this runs every sim tick.
    return bool(np.isfinite(np.concatenate(arrays, axis=None)).all())


class FaultInjector(StepHook):
    """Decides the injected faults of a run, draw by draw."""

    def __init__(self, faults: FaultsConfig, *, seed: int) -> None:
        self.faults = faults
        children = np.random.SeedSequence([seed, FAULT_STREAM]).spawn(len(_KINDS))
        self._rng = {kind: np.random.default_rng(child) for kind, child in zip(_KINDS, children)}
        self._last_finite: RobotState | None = None
        self.holding = False
        """The latest :meth:`measure` returned a held measurement."""

    def extra_delay_ticks(self, layer: str) -> int:
        """``faults.mpc_latency_ticks`` for the MPC."""
        return self.faults.mpc_latency_ticks if layer == "mpc" else 0

    def after_reset(self, step: LayerStep) -> None:
        self._measure_step(step)

    def before_layer(self, step: LayerStep) -> None:
        """Skip the MPC or WBC call when its failure is drawn."""
        if step.layer in ("mpc", "wbc") and self.layer_fails(step.layer):
            step.skip()

    def after_layer(self, step: LayerStep) -> None:
        if step.layer == "sim":
            self._measure_step(step)

    def _measure_step(self, step: LayerStep) -> None:
        assert step.state is not None  # the simulator's steps carry the true state
        step.measurement = self.measure(step.state)
        step.measurement_held = self.holding

    def _happens(self, kind: str, probability: float) -> bool:
        return probability > 0.0 and bool(self._rng[kind].random() < probability)

    def layer_fails(self, layer: str) -> bool:
        """Whether this call of ``layer`` (``"mpc"`` or ``"wbc"``) is to fail."""
        return self._happens(f"{layer}_failure", getattr(self.faults, f"{layer}_failure_probability"))

    def measure(self, state: RobotState) -> RobotState:
        """What the controllers see of ``state``: noisy, possibly NaN, and then,
        when not finite, the last finite measurement instead (``holding``)."""
        measured = self._noisy(state) if self.faults.noisy else state
        if self._happens("measurement_nan", self.faults.measurement_nan_probability):
            measured = _nan_like(measured)
        self.holding = not state_is_finite(measured) and self._last_finite is not None
        if self.holding:
            return self._last_finite
        self._last_finite = measured
        return measured

    def _noisy(self, state: RobotState) -> RobotState:
        sigma, rng, m = self.faults.measurement_noise, self._rng["measurement_noise"], state.mass
        c = state.centroidal
        com_noise = rng.normal(0.0, sigma.com_position, 3)
        velocity_noise = rng.normal(0.0, sigma.com_velocity, 3)
        centroidal = CentroidalState(
            c.com_position + com_noise,
            c.linear_momentum + m * velocity_noise,
            c.angular_momentum + m * rng.normal(0.0, sigma.angular_momentum, 3),
        )
        qpos, qvel = state.qpos, state.qvel
        if qpos is not None and qvel is not None:
            qpos, qvel = qpos.copy(), qvel.copy()
            qpos[:3] += com_noise  # the base moves with the CoM estimate
            qpos[7:] += rng.normal(0.0, sigma.joint_position, len(qpos) - 7)
            qvel[:3] += velocity_noise
            qvel[6:] += rng.normal(0.0, sigma.joint_velocity, len(qvel) - 6)
        return replace(state, centroidal=centroidal, qpos=qpos, qvel=qvel)


def _nan_like(state: RobotState) -> RobotState:
    """``state`` with every measured number NaN (a dropped sensor sample)."""
    nan3 = np.full(3, np.nan)
    return replace(
        state,
        centroidal=CentroidalState(nan3, nan3, nan3),
        contact_positions={name: nan3.copy() for name in state.contact_positions},
        qpos=None if state.qpos is None else np.full_like(state.qpos, np.nan),
        qvel=None if state.qvel is None else np.full_like(state.qvel, np.nan),
    )
