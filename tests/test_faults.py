"""Fault injection (scenario.faults): seeded, counted, and survived by the loop."""

from __future__ import annotations

import numpy as np

from layered_locomotion.config.stack import StackConfig
from layered_locomotion.scheduler import Stack
from layered_locomotion.testing.fakes import EventLog, FakeMpc, FakePlanner, FakeSim, FakeWbc

RATES = {"planner": 10, "mpc": 50, "wbc": 200, "sim": 1000}


class SeeingWbc(FakeWbc):
    """Records the tick of each call and of the measurement it was given."""

    def __init__(self, log: EventLog) -> None:
        super().__init__(log)
        self.measurements: list[tuple[int, int, np.ndarray]] = []

    def step(self, state, plan, mpc, *, tick, time):
        self.measurements.append((tick, state.tick, state.centroidal.com_position.copy()))
        return super().step(state, plan, mpc, tick=tick, time=time)


def run(faults: dict, *, seed: int = 0, delay_mpc: int = 0, rates: dict = RATES):
    config = StackConfig.model_validate({
        "schedule": {"rates": rates, "duration_s": 1.0, "seed": seed, "delay_ticks": {"mpc": delay_mpc}},
        "planner": {"kind": "footsteps"}, "mpc": {"kind": "nominal"},
        "wbc": {"kind": "passthrough"}, "sim": {"kind": "centroidal"},
        "scenario": {"faults": faults},
    })
    log = EventLog()
    wbc = SeeingWbc(log)
    stack = Stack(config=config, planner=FakePlanner(log), mpc=FakeMpc(log), wbc=wbc,
                  sim=FakeSim(log, base_dt=1e-3, period_ticks=1))
    return stack.run(), log, wbc


def test_injected_failures_take_the_fallback_path_and_are_seeded():
    result, log, _ = run({"mpc_failure_probability": 0.3, "wbc_failure_probability": 0.2})
    assert result.success
    mpc_calls, wbc_calls = log.count("mpc"), log.count("wbc")
    assert result.injected_failures["mpc"] + mpc_calls == 50  # every firing either ran or failed
    assert 5 < result.injected_failures["mpc"] < 25
    assert result.fallbacks["mpc"] == result.injected_failures["mpc"]
    assert result.fallbacks["wbc"] == result.injected_failures["wbc"] > 10
    assert result.call_counts["wbc"] == wbc_calls and wbc_calls + result.injected_failures["wbc"] <= 200
    assert result.summary()["injected_failures"] == result.injected_failures
    again, log_again, _ = run({"mpc_failure_probability": 0.3, "wbc_failure_probability": 0.2})
    assert log_again.events == log.events  # same seed, same faults
    other, log_other, _ = run({"mpc_failure_probability": 0.3, "wbc_failure_probability": 0.2}, seed=1)
    assert log_other.events != log.events
    # One fault kind's draws do not move another's.
    alone, log_alone, _ = run({"mpc_failure_probability": 0.3})
    assert log_alone.ticks("mpc") == log.ticks("mpc")


def test_mpc_latency_adds_to_the_configured_delay():
    def first_use_of_the_tick_20_solution(**options) -> int:
        _, log, _ = run(options.pop("faults", {}), rates={**RATES, "wbc": 1000}, **options)
        return min(tick for consumer, tick, made in log.seen if consumer == "wbc" and made == 20)

    assert first_use_of_the_tick_20_solution() == 20
    assert first_use_of_the_tick_20_solution(delay_mpc=1) == 21
    assert first_use_of_the_tick_20_solution(delay_mpc=1, faults={"mpc_latency_ticks": 2}) == 23


def test_nan_measurements_are_replaced_by_the_last_finite_one_and_counted():
    result, _, wbc = run({"measurement_nan_probability": 0.2})
    assert result.success
    assert all(np.all(np.isfinite(com)) for _, _, com in wbc.measurements)
    stale = sum(1 for tick, measured_at, _ in wbc.measurements if measured_at != tick)
    assert stale == result.held_measurements["wbc"] > 10
    assert result.held_measurements["mpc"] > 0


def test_noise_reaches_the_controllers_not_the_log():
    result, _, wbc = run({"measurement_noise": {"com_position": 0.01}})
    seen = np.array([com for _, _, com in wbc.measurements])
    assert 0.005 < np.std(seen[:, 0]) < 0.02
    np.testing.assert_array_equal(result.log["com"][:, 0], 0.0)  # the log records the truth
