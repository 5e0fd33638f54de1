"""Scheduler: exact call counts, what fires at tick 0, order, holds, delays."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from layered_locomotion.config.schedule import ScheduleConfig
from layered_locomotion.config.stack import StackConfig
from layered_locomotion.messages import WbcCommand
from layered_locomotion.scheduler import Hold, Stack
from layered_locomotion.scheduler.recorder import Recorder
from layered_locomotion.testing.fakes import EventLog, FakeMpc, FakePlanner, FakeSim, FakeWbc

LAYER_CONFIGS = {
    "planner": {"kind": "footsteps"},
    "mpc": {"kind": "nominal"},
    "wbc": {"kind": "passthrough"},
    "sim": {"kind": "centroidal"},
}


def make_stack(schedule: dict, *, fail_at=frozenset()) -> tuple[Stack, EventLog]:
    config = StackConfig.model_validate({"schedule": schedule, **LAYER_CONFIGS})
    log = EventLog()
    sched = config.schedule
    stack = Stack(
        config=config,
        planner=FakePlanner(log),
        mpc=FakeMpc(log, fail_at=fail_at),
        wbc=FakeWbc(log),
        sim=FakeSim(log, base_dt=sched.base_dt, period_ticks=sched.period_ticks("sim")),
    )
    return stack, log


RATES = {"planner": 10, "mpc": 50, "wbc": 200, "sim": 1000}


def test_exact_call_counts_and_tick_zero():
    stack, log = make_stack({"base_rate_hz": 1000, "rates": RATES, "duration_s": 1.0})
    result = stack.run()
    assert result.completed and result.ticks_run == 1000
    assert result.call_counts == {"planner": 10, "mpc": 50, "wbc": 200, "sim": 1000}
    for layer, rate in RATES.items():
        assert log.count(layer) == rate
        ticks = log.ticks(layer)
        assert ticks[0] == 0  # every layer fires at k = 0
        assert ticks == list(range(0, 1000, 1000 // rate))


def test_fixed_order_within_a_tick():
    stack, log = make_stack({"base_rate_hz": 1000, "rates": RATES, "duration_s": 0.2})
    stack.run()
    order = {"planner": 0, "mpc": 1, "wbc": 2, "sim": 3}
    by_tick: dict[int, list[str]] = {}
    for layer, tick in log.events:
        by_tick.setdefault(tick, []).append(layer)
    assert by_tick[0] == ["planner", "mpc", "wbc", "sim"]
    for layers in by_tick.values():
        assert [order[x] for x in layers] == sorted(order[x] for x in layers)


def test_holds_carry_the_producer_tick_and_age():
    stack, log = make_stack({"base_rate_hz": 1000, "rates": RATES, "duration_s": 0.1})
    stack.run()
    # WBC at tick 25 uses the MPC output of tick 20 (zero-order hold, age 5).
    seen = {(consumer, tick): producer for consumer, tick, producer in log.seen}
    assert seen[("wbc", 25)] == 20
    assert seen[("wbc", 20)] == 20  # same-tick output is visible with no delay
    assert seen[("sim", 7)] == 5  # sim at 1 kHz holds the 200 Hz command
    assert seen[("mpc", 20)] == 0  # 10 Hz plan made at tick 0


def test_delay_ticks_postpone_visibility():
    stack, log = make_stack(
        {"base_rate_hz": 1000, "rates": RATES, "delay_ticks": {"mpc": 3}, "duration_s": 0.1}
    )
    stack.run()
    wbc_seen = {tick: producer for consumer, tick, producer in log.seen if consumer == "wbc"}
    assert 0 not in wbc_seen  # no MPC output yet at tick 0: the WBC does not fire
    assert wbc_seen[5] == 0  # the tick-0 solution is visible from tick 3
    assert wbc_seen[20] == 0  # the tick-20 solution is not visible before tick 23
    assert wbc_seen[25] == 20


def test_hold_unit():
    hold: Hold[str] = Hold(delay_ticks=2)
    hold.put("a", tick=0)
    assert hold.value is None
    hold.advance(1)
    assert hold.value is None
    hold.advance(2)
    assert hold.value == "a" and hold.held.made_at == 0 and hold.held.age(7) == 7


@pytest.mark.parametrize("rate", [300.0, 333.3, 7.0])
def test_non_integer_rate_ratio_rejected(rate):
    with pytest.raises(ValidationError, match="does not divide"):
        ScheduleConfig(base_rate_hz=1000, rates={"mpc": rate})


def test_duration_must_be_whole_ticks():
    with pytest.raises(ValidationError, match="whole number of base ticks"):
        ScheduleConfig(base_rate_hz=1000, duration_s=0.0005)


def test_time_is_computed_from_ticks():
    schedule = ScheduleConfig(base_rate_hz=1000, duration_s=1000)
    assert schedule.time_of(999_999) == 999_999 / 1000  # not an accumulated sum
    assert schedule.n_ticks == 1_000_000


def test_solver_failure_is_handled_by_fallback_and_counted():
    stack, log = make_stack(
        {"base_rate_hz": 1000, "rates": RATES, "duration_s": 0.2}, fail_at=frozenset({40, 60})
    )
    result = stack.run()
    assert result.completed and result.success
    assert result.fallbacks["mpc"] == 2
    assert result.call_counts["mpc"] == 10
    # the WBC kept running on the shifted previous solution
    assert result.call_counts["wbc"] == 40
    fallback_rows = result.log["mpc_fallback"]
    assert fallback_rows.any()


def test_first_solve_failure_keeps_loop_alive():
    stack, log = make_stack(
        {"base_rate_hz": 1000, "rates": RATES, "duration_s": 0.1}, fail_at=frozenset({0})
    )
    result = stack.run()
    assert result.completed
    assert result.fallbacks["mpc"] == 1
    seen = {tick: producer for consumer, tick, producer in log.seen if consumer == "wbc"}
    assert 0 not in seen and seen[20] == 20


def test_runs_are_deterministic():
    first, _ = make_stack({"base_rate_hz": 1000, "rates": RATES, "duration_s": 0.1})
    second, _ = make_stack({"base_rate_hz": 1000, "rates": RATES, "duration_s": 0.1})
    a, b = first.run().log, second.run().log
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def test_unexpected_exception_is_reported_with_the_recorded_log():
    stack, log = make_stack({"base_rate_hz": 1000, "rates": RATES, "duration_s": 0.1})

    def broken(state, plan, mpc, *, tick, time):
        if tick == 50:
            raise ZeroDivisionError("bug in a plugin")
        return FakeWbc.step(stack.wbc, state, plan, mpc, tick=tick, time=time)

    stack.wbc.step = broken
    result = stack.run()
    assert not result.success and not result.completed
    assert "ZeroDivisionError" in result.error and "bug in a plugin" in result.error
    assert result.ticks_run == 50 and len(result.log["time"]) == 51


class _LimpWbc(FakeWbc):
    """Commands no force: the reduced model falls freely."""

    def step(self, state, plan, mpc, *, tick, time):
        super().step(state, plan, mpc, tick=tick, time=time)
        return WbcCommand(tick=tick)


class _CountingRecorder(Recorder):
    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.rows_at: list[float] = []

    def record(self, state, plan, mpc, command=None) -> None:
        self.rows_at.append(state.time)
        super().record(state, plan, mpc, command)


def test_a_simulator_period_of_two_ticks():
    # Sim at 500 Hz on a 1 kHz tick: it steps on even ticks over 2 ms, the WBC every tick.
    from layered_locomotion.scheduler.loop import layer_context
    from layered_locomotion.sim.centroidal import CentroidalSimulator

    config = StackConfig.model_validate({
        "schedule": {"base_rate_hz": 1000, "rates": {**RATES, "wbc": 1000, "sim": 500}, "duration_s": 0.2},
        **LAYER_CONFIGS,
    })
    assert config.schedule.period_ticks("sim") == 2
    log = EventLog()
    sim = CentroidalSimulator(config.sim, layer_context(config, "sim", np.random.default_rng(0)))
    stack = Stack(config=config, planner=FakePlanner(log), mpc=FakeMpc(log), wbc=_LimpWbc(log), sim=sim)
    recorder = _CountingRecorder(base_dt=config.schedule.base_dt)
    result = stack.run(recorder=recorder)
    assert result.completed and result.ticks_run == 200 and result.sim_time_s == 0.2
    assert result.call_counts == {"planner": 2, "mpc": 10, "wbc": 200, "sim": 100}
    # One row at reset and one per sim step, at the time the step ends: 0, 2, ..., 200 ms.
    expected_times = np.arange(101) * 0.002
    np.testing.assert_allclose(recorder.rows_at, expected_times, rtol=0, atol=1e-15)
    np.testing.assert_allclose(result.log["time"], expected_times, rtol=0, atol=1e-15)
    # Each step integrates its whole 2 ms: free fall from rest, z = z0 − g t²/2 at every row.
    z = result.log["com"][:, 2]
    np.testing.assert_allclose(z, z[0] - 0.5 * 9.81 * expected_times**2, rtol=0, atol=1e-12)
