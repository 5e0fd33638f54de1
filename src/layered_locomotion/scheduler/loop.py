"""The tick loop.

Rules (checked by tests):

* time is an integer tick ``k``; ``t = k * base_dt`` is computed, never accumulated;
* within a tick the order is fixed: planner -> MPC -> WBC -> sim;
* step hooks (:mod:`~layered_locomotion.scheduler.hooks`) are called around
  every layer call in a fixed order: the fault injector first, then the
  stack's hooks in the order they were added, then the recorder last;
* a layer fires when ``k % period == 0``, so every layer fires at ``k = 0``;
* outputs go into zero-order holds stamped with the tick they were made at and
  become visible ``delay_ticks`` later; a consumer whose input has not arrived
  yet does not fire, and the simulator then receives an empty (passive) command;
* wall-clock pacing (``real_time``) only sleeps; measured solve times are logged
  and never fed back into control;
* a :class:`~layered_locomotion.exceptions.SolverError` escaping a layer does
  not crash the loop: the held output stays in use (zero-order hold), the event
  is counted in ``RunResult.fallbacks`` and the run goes on; a failure injected
  by ``scenario.faults`` takes the same path (the layer is not called);
* the layers see the measurement the hooks leave after the simulator's step:
  :class:`~layered_locomotion.scheduler.faults.FaultInjector` adds noise and NaN
  samples and replaces a measurement that is not finite by the last finite one,
  counted per layer that used it in ``RunResult.held_measurements``;
* a layer named in ``schedule.parallel`` (the MPC, with ``delay_ticks >= 1``)
  steps in a worker process: it is sent the inputs of tick k when it fires
  and the loop waits for its output at the start of tick k + delay, before
  the holds advance, so every consumer sees what the serial run shows it;
  outputs still pending when the loop ends are collected too (their solves
  are recorded as in the serial run); a worker that dies stops the run with
  ``error`` saying so;
* any other exception stops the run, but :meth:`Stack.run` still returns a
  result with what was recorded and ``error`` naming the exception and where
  it was raised.
"""

from __future__ import annotations

import time as wall
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from layered_locomotion.config.checks import check_config
from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.stack import StackConfig
from layered_locomotion.exceptions import ConfigError, SolverError
from layered_locomotion.interfaces import (
    CentroidalMpc,
    SimulationBackend,
    TrajectoryPlanner,
    WholeBodyController,
)
from layered_locomotion.messages import FallCause, RobotState, WbcCommand
from layered_locomotion.registry import LAYERS
from layered_locomotion.scheduler.faults import FaultInjector
from layered_locomotion.scheduler.holds import Hold
from layered_locomotion.scheduler.hooks import LayerStep, StepHook
from layered_locomotion.scheduler.mpc_solves import MpcSolveLog, constraint_summary
from layered_locomotion.scheduler.recorder import Recorder
from layered_locomotion.scheduler.worker import LayerWorker, failure_report

ProgressCallback = Callable[[int, int], None]
"""Called as ``progress(ticks_done, ticks_total)``."""


@dataclass
class RunResult:
    """Outcome of a run.

    Attributes:
        success: the run completed all ticks and the robot did not fall.
        completed: all ticks ran (False if stopped by a fall or an error).
        fell: the simulator reported a fall (a non-foot body touched the ground,
            or the reduced model left its valid region).
        error: message of the error that stopped the run, if any.
        ticks_run: ticks executed.
        sim_time_s: simulated time [s].
        wall_time_s: wall-clock time of the loop [s].
        call_counts: layer -> number of times it fired.
        fallbacks: layer -> number of failures handled by a fallback (solver
            failures, and the injected ones).
        solve_times_s: layer -> list of wall-clock step durations [s].
        log: recorded time series (name -> array, first axis is time).
        injected_failures: layer -> failures injected by ``scenario.faults``
            (also counted in ``fallbacks``).
        held_measurements: layer -> calls that got the last finite measurement
            because the current one was not finite.
        sim_warnings: the simulator's warnings, name -> count (e.g. MuJoCo's
            ``mjWARN_BADQACC``).
        mpc_solves: one row per MPC call: residuals, convergence and the
            stability quantities (:mod:`~layered_locomotion.scheduler.mpc_solves`).
        fall_cause: what the simulator said made the first fall (``None``: no
            fall, or a simulator that does not say).
        planner_summary: the planner's entries of the summary
            (``TrajectoryPlanner.run_summary``, e.g. ``walking``).
    """

    success: bool
    completed: bool
    fell: bool
    error: str | None
    ticks_run: int
    sim_time_s: float
    wall_time_s: float
    call_counts: dict[str, int]
    fallbacks: dict[str, int]
    solve_times_s: dict[str, list[float]]
    log: dict[str, np.ndarray] = field(repr=False)
    mpc_solves: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    injected_failures: dict[str, int] = field(default_factory=dict)
    held_measurements: dict[str, int] = field(default_factory=dict)
    sim_warnings: dict[str, int] = field(default_factory=dict)
    fall_cause: FallCause | None = None
    planner_summary: dict[str, Any] = field(default_factory=dict)

    @property
    def real_time_factor(self) -> float:
        """Simulated time per wall-clock time (> 1 is faster than real time)."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")

    def median_solve_ms(self) -> dict[str, float | None]:
        """Layer -> median step duration [ms] (None if it never fired)."""
        return {
            layer: (float(np.median(times)) * 1e3 if times else None)
            for layer, times in self.solve_times_s.items()
        }

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary of the run."""
        return {
            "success": self.success,
            "completed": self.completed,
            "fell": self.fell,
            "error": self.error,
            "ticks_run": self.ticks_run,
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "real_time_factor": self.real_time_factor,
            "call_counts": dict(self.call_counts),
            "fallbacks": dict(self.fallbacks),
            "injected_failures": dict(self.injected_failures),
            "held_measurements": dict(self.held_measurements),
            "sim_warnings": dict(self.sim_warnings),
            "median_solve_ms": self.median_solve_ms(),
            "mpc_constraints": constraint_summary(self.mpc_solves),
            **self.planner_summary,
        }


class Stack:
    """Four built layers and the schedule that drives them.

    ``rng_states``: layer -> ``bit_generator.state`` of the generator when that
    layer was built (set by :func:`build_stack`); a layer in
    ``schedule.parallel`` is rebuilt from it in its worker process.
    """

    def __init__(
        self,
        *,
        config: StackConfig,
        planner: TrajectoryPlanner,
        mpc: CentroidalMpc,
        wbc: WholeBodyController,
        sim: SimulationBackend,
        rng_states: Mapping[str, dict[str, Any]] | None = None,
        hooks: Sequence[StepHook] = (),
    ) -> None:
        self.config = config
        self.hooks: list[StepHook] = []
        for hook in hooks:
            self.add_hook(hook)
        self.rng_states = dict(rng_states or {})
        self.schedule = config.schedule
        self.planner = planner
        self.mpc = mpc
        self.wbc = wbc
        self.sim = sim
        self.periods = {layer: self.schedule.period_ticks(layer) for layer in LAYERS}

    def add_hook(self, hook: StepHook) -> None:
        """Add a step hook (:mod:`~layered_locomotion.scheduler.hooks`) to every
        later run; hooks are called in the order they were added, after the
        fault injector and before the recorder.

        Raises:
            ConfigError: ``hook`` is not a :class:`~layered_locomotion.scheduler.hooks.StepHook`.
        """
        if not isinstance(hook, StepHook):
            raise ConfigError(f"a step hook must subclass StepHook, got {type(hook).__name__}", path="hooks")
        self.hooks.append(hook)

    def run(
        self,
        *,
        progress: ProgressCallback | None = None,
        stop_on_fall: bool = True,
        recorder: Recorder | None = None,
    ) -> RunResult:
        """Run the whole schedule and return the result; never raises for a
        solver failure or a fall (they are reported in the result).

        ``recorder``: the hook that fills ``RunResult.log`` (default: a new
        :class:`~layered_locomotion.scheduler.recorder.Recorder`). The stack's
        hooks are the same objects in every run.

        BLAS runs single-threaded for the run: a multi-threaded BLAS sums in
        an order that depends on its thread count, and the results must not
        depend on the cores a run gets (a parallel layer's worker has one).
        The layers' matrices are small; threads would not pay anyway."""
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return self._run(progress=progress, stop_on_fall=stop_on_fall, recorder=recorder)

    def _run(self, *, progress: ProgressCallback | None, stop_on_fall: bool, recorder: Recorder | None) -> RunResult:
        schedule = self.schedule
        recorder = recorder or Recorder(base_dt=schedule.base_dt)
        hooks: list[StepHook] = [FaultInjector(self.config.scenario.faults, seed=schedule.seed), *self.hooks, recorder]
        delays = schedule.delay_ticks

        def hold_for(layer: str) -> Hold:
            return Hold(getattr(delays, layer) + sum(hook.extra_delay_ticks(layer) for hook in hooks))

        plan_hold: Hold = hold_for("planner")
        mpc_hold: Hold = hold_for("mpc")
        wbc_hold: Hold = hold_for("wbc")
        counts = {layer: 0 for layer in LAYERS}
        fallbacks = {layer: 0 for layer in LAYERS}
        injected = {layer: 0 for layer in LAYERS}
        held = {layer: 0 for layer in LAYERS if layer != "sim"}
        solve_times: dict[str, list[float]] = {layer: [] for layer in LAYERS}
        mpc_solves = MpcSolveLog()
        error: str | None = None
        fell = False
        fall_cause: FallCause | None = None
        tick = 0
        now = 0.0
        holding = False  # the controllers' measurement is a held (earlier) one
        n_ticks = schedule.n_ticks
        start = wall.perf_counter()

        def count_call(layer: str) -> None:
            counts[layer] += 1
            if layer in held and holding:
                held[layer] += 1

        def timed(layer: str, call: Callable[[], Any]) -> Any:
            count_call(layer)
            began = wall.perf_counter()
            try:
                return call()
            finally:
                solve_times[layer].append(wall.perf_counter() - began)

        def before(layer: str, *, command: WbcCommand | None = None) -> LayerStep:
            step = LayerStep(
                layer=layer, tick=tick, time=now, measurement=state, plan=plan_hold.value, mpc=mpc_hold.value,
                command=command, measurement_held=holding,
            )
            for hook in hooks:
                hook.before_layer(step)
            if step.skipped:  # an injected failure: as for a SolverError, the held output stays
                injected[layer] += 1
                fallbacks[layer] += 1
            return step

        def after(step: LayerStep) -> None:
            for hook in hooks:
                hook.after_layer(step)

        remote: LayerWorker | None = None

        def collect_mpc(until_tick: float) -> None:
            # The worker's outputs due by ``until_tick``, handled as the serial path handles them.
            assert remote is not None
            while (made_at := remote.next_tick()) is not None and made_at + mpc_hold.delay_ticks <= until_tick:
                output = remote.collect()
                solve_times["mpc"].append(output.duration_s)
                if output.solver_error is not None:
                    fallbacks["mpc"] += 1  # keep holding the previous output
                    continue
                solution = output.value
                if solution.fallback:
                    fallbacks["mpc"] += 1
                mpc_hold.put(solution, tick=made_at)
                mpc_solves.record(solution, time=schedule.time_of(made_at))

        try:
            if "mpc" in schedule.parallel:
                remote = self._mpc_worker()
                start = wall.perf_counter()  # the worker's start-up is build time, not run time
            truth: RobotState = self.sim.reset(plan=self.planner.initial_plan())
            reset = LayerStep(
                layer="sim", tick=0, time=schedule.time_of(0), measurement=truth, plan=plan_hold.value,
                mpc=mpc_hold.value, state=truth, output=truth,
            )
            for hook in hooks:
                hook.after_reset(reset)
            state, holding = reset.measurement, reset.measurement_held  # what the controllers see
            for layer in (self.planner, self.mpc, self.wbc):
                layer.reset(initial_state=state)
            if remote is not None:
                remote.reset(initial_state=state)
            for tick in range(n_ticks):
                now = schedule.time_of(tick)
                if remote is not None:
                    collect_mpc(tick)
                for hold in (plan_hold, mpc_hold, wbc_hold):
                    hold.advance(tick)
                if tick % self.periods["planner"] == 0:
                    step = before("planner")
                    if not step.skipped:
                        step.output = timed("planner", lambda: self.planner.step(state, tick=tick, time=now))
                        plan_hold.put(step.output, tick=tick)
                    after(step)
                if tick % self.periods["mpc"] == 0 and plan_hold.value is not None:
                    step = before("mpc")
                    if step.skipped:
                        pass
                    elif remote is not None:
                        count_call("mpc")
                        remote.submit(state, plan_hold.value, tick=tick, time=now)
                    else:
                        try:
                            solution = timed(
                                "mpc",
                                lambda: self.mpc.step(state, plan_hold.value, tick=tick, time=now),
                            )
                            if solution.fallback:
                                fallbacks["mpc"] += 1
                            mpc_hold.put(solution, tick=tick)
                            mpc_solves.record(solution, time=now)
                            step.output = solution
                        except SolverError:
                            fallbacks["mpc"] += 1  # keep holding the previous output
                    after(step)
                if (
                    tick % self.periods["wbc"] == 0
                    and plan_hold.value is not None
                    and mpc_hold.value is not None
                ):
                    step = before("wbc")
                    if not step.skipped:
                        try:
                            step.output = timed(
                                "wbc",
                                lambda: self.wbc.step(
                                    state, plan_hold.value, mpc_hold.value, tick=tick, time=now
                                ),
                            )
                            wbc_hold.put(step.output, tick=tick)
                        except SolverError:
                            fallbacks["wbc"] += 1
                    after(step)
                if tick % self.periods["sim"] == 0:
                    step = before("sim", command=wbc_hold.value or WbcCommand(tick=tick))
                    command = step.command
                    truth = timed("sim", lambda: self.sim.step(command, tick=tick, time=now))
                    step.output = step.state = step.measurement = truth
                    after(step)
                    state, holding = step.measurement, step.measurement_held
                    if truth.fallen:
                        if not fell:
                            fall_cause = truth.fall_cause
                        fell = True
                        if stop_on_fall:
                            for hook in hooks:
                                hook.after_tick(tick=tick, time=now)
                            tick += 1
                            break
                for hook in hooks:
                    hook.after_tick(tick=tick, time=now)
                if schedule.real_time:
                    lag = schedule.time_of(tick + 1) - (wall.perf_counter() - start)
                    if lag > 0:
                        wall.sleep(lag)
                if progress is not None and (tick + 1) % max(1, n_ticks // 100) == 0:
                    progress(tick + 1, n_ticks)
            else:
                tick = n_ticks
            if remote is not None:
                collect_mpc(float("inf"))  # solves the serial run made (and recorded) too
        except Exception as failure:  # a bug in a layer or a hook: report it, keep what was recorded
            error = failure_report(failure)
        finally:
            if remote is not None:
                remote.close()
            self.sim.close()
        for hook in hooks:
            try:
                hook.after_run()
            except Exception as failure:
                error = error or failure_report(failure)
        sim_warnings = dict(self.sim.warning_counts())
        fallbacks["wbc"] += self.wbc.fallback_count  # failures the controller handled itself
        log = recorder.arrays()
        try:
            planner_summary = self.planner.run_summary(log)
        except Exception as failure:  # a bug in the planner's summary: reported like a layer's
            planner_summary, error = {}, error or failure_report(failure)
        completed = error is None and not (fell and stop_on_fall) and tick == n_ticks
        return RunResult(
            success=completed and not fell,
            completed=completed,
            fell=fell,
            error=error,
            ticks_run=tick,
            sim_time_s=schedule.time_of(tick),
            wall_time_s=wall.perf_counter() - start,
            call_counts=counts,
            fallbacks=fallbacks,
            solve_times_s=solve_times,
            log=log,
            mpc_solves=mpc_solves.arrays(),
            injected_failures=injected,
            held_measurements=held,
            sim_warnings=sim_warnings,
            fall_cause=fall_cause,
            planner_summary=planner_summary,
        )

    def _mpc_worker(self) -> LayerWorker:
        if "mpc" not in self.rng_states:
            raise ConfigError(
                "a layer run in a worker is rebuilt from the generator state build_stack() gave it; "
                "build this stack with build_stack()",
                path="schedule.parallel",
            )
        return LayerWorker(config=self.config, layer="mpc", rng_state=self.rng_states["mpc"])


def layer_context(config: StackConfig, layer: str, rng: np.random.Generator) -> BuildContext:
    """What ``layer`` of ``config`` receives at build time."""
    return BuildContext(
        robot=config.robot,
        scenario=config.scenario,
        base_dt=config.schedule.base_dt,
        period_ticks=config.schedule.period_ticks(layer),
        rng=rng,
    )


def build_layer(config: StackConfig, layer: str, *, rng: np.random.Generator | None = None) -> Any:
    """Build one layer of ``config`` alone (e.g. to unit-test it)."""
    rng = rng if rng is not None else np.random.default_rng(config.schedule.seed)
    return getattr(config, layer).build(layer_context(config, layer, rng))


def build_stack(config: StackConfig, *, hooks: Sequence[StepHook] = ()) -> Stack:
    """Check ``config`` (:func:`~layered_locomotion.config.checks.check_config`) and
    build every layer of it (imports the heavy implementations); ``hooks``:
    step hooks of the stack (:meth:`Stack.add_hook`)."""
    check_config(config)
    rng = np.random.default_rng(config.schedule.seed)
    layers, rng_states = {}, {}
    for layer in LAYERS:  # in order, all from one generator
        rng_states[layer] = rng.bit_generator.state
        layers[layer] = build_layer(config, layer, rng=rng)
    return Stack(config=config, rng_states=rng_states, hooks=hooks, **layers)
