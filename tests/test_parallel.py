"""schedule.parallel: the MPC in a worker process gives the serial run with the
same delay, bit for bit; its failures take the serial paths; a dead worker
stops the run with an error instead of hanging it."""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import pickle
import re
from pathlib import Path

import numpy as np
import pytest

from layered_locomotion.config.stack import load_config
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.scheduler import build_layer, build_stack
from layered_locomotion.scheduler.worker import LayerWorker

TROT = Path(__file__).resolve().parents[1] / "configs" / "aliengo_trot_flat.yaml"
# The MPC at 50 Hz, consumed one period (20 ticks) late.
SHORT = ["schedule.duration_s=0.5", "schedule.rates.mpc=50", "schedule.delay_ticks.mpc=20"]


def test_parallel_needs_a_delay_and_names_the_field():
    with pytest.raises(ConfigError, match=r"delay_ticks\.mpc >= 1") as caught:
        load_config(TROT, overrides=["schedule.parallel=[mpc]"])
    assert caught.value.path == "schedule.parallel"
    with pytest.raises(ConfigError, match="'wbc' cannot run in a worker") as caught:
        load_config(TROT, overrides=["schedule.parallel=[wbc]", "schedule.delay_ticks.wbc=5"])
    assert caught.value.path == "schedule.parallel"
    assert load_config(TROT, overrides=[*SHORT, "schedule.parallel=[mpc]"]).schedule.parallel == ["mpc"]


def test_messages_pickle_with_their_read_only_mappings():
    config = load_config(TROT)
    sim, planner = build_layer(config, "sim"), build_layer(config, "planner")
    state = sim.reset(plan=planner.initial_plan())
    planner.reset(initial_state=state)
    plan = planner.step(state, tick=0, time=0.0)
    copy = pickle.loads(pickle.dumps(plan))
    assert type(copy.contact_plan.phases) is type(plan.contact_plan.phases)
    assert copy.contact_plan.phases.keys() == plan.contact_plan.phases.keys()


def test_parallel_run_is_bit_identical_to_the_serial_run_with_the_same_delay():
    serial_stack = build_stack(load_config(TROT, overrides=SHORT))
    serial = serial_stack.run()
    cores = os.sched_getaffinity(0)
    parallel = build_stack(load_config(TROT, overrides=[*SHORT, "schedule.parallel=[mpc]"])).run()
    assert os.sched_getaffinity(0) == cores  # the loop's cores are given back
    assert serial.success and parallel.success, (serial.error, parallel.error)
    assert parallel.call_counts == serial.call_counts == {"planner": 25, "mpc": 25, "wbc": 96, "sim": 500}
    assert parallel.fallbacks == serial.fallbacks
    assert len(parallel.solve_times_s["mpc"]) == 25
    assert parallel.log.keys() == serial.log.keys()
    for name, series in serial.log.items():
        np.testing.assert_array_equal(parallel.log[name], series, err_msg=name)
    assert parallel.mpc_solves.keys() == serial.mpc_solves.keys()
    for name, column in serial.mpc_solves.items():
        np.testing.assert_array_equal(parallel.mpc_solves[name], column, err_msg=name)
    # The delay is real: without it the run differs.
    undelayed = build_stack(load_config(TROT, overrides=SHORT[:1])).run()
    assert not np.array_equal(undelayed.log["com"], serial.log["com"])


def test_worker_failures_take_the_serial_paths():
    from threadpoolctl import threadpool_limits

    # The worker's BLAS is single-threaded, as a run's is (Stack.run): compare like with like.
    with threadpool_limits(limits=1, user_api="blas"):
        _worker_failures_take_the_serial_paths()


def _worker_failures_take_the_serial_paths():
    config = load_config(TROT, overrides=[*SHORT, "schedule.parallel=[mpc]"])
    stack = build_stack(config)
    state = stack.sim.reset(plan=stack.planner.initial_plan())
    stack.planner.reset(initial_state=state)
    plan = stack.planner.step(state, tick=0, time=0.0)
    centroidal = dataclasses.replace(state.centroidal, com_position=np.full(3, np.nan))
    broken = dataclasses.replace(state, centroidal=centroidal)
    with LayerWorker(config=config, layer="mpc", rng_state=stack.rng_states["mpc"]) as worker:
        worker.reset(initial_state=state)
        stack.mpc.reset(initial_state=state)
        worker.submit(broken, plan, tick=0, time=0.0)  # no previous solution: the SolverError comes back
        first = worker.collect()
        assert first.value is None and first.solver_error.status == "non_finite_parameters"
        with pytest.raises(type(first.solver_error), match=re.escape(str(first.solver_error))):
            stack.mpc.step(broken, plan, tick=0, time=0.0)
        for tick, sent in ((0, state), (20, broken)):  # then a solve, then the shifted fallback
            worker.submit(sent, plan, tick=tick, time=tick / 1000)
            remote = worker.collect().value
            local = stack.mpc.step(sent, plan, tick=tick, time=tick / 1000)
            assert remote.fallback == local.fallback == (tick == 20)
            np.testing.assert_array_equal(remote.com_position, local.com_position)
        assert worker.fallback_count == stack.mpc.fallback_count == 1
    assert not worker._process.is_alive()


def test_a_dead_worker_stops_the_run_with_an_error():
    stack = build_stack(load_config(TROT, overrides=[*SHORT, "schedule.parallel=[mpc]"]))

    def kill_worker(done: int, total: int) -> None:
        if done >= 100:
            for child in multiprocessing.active_children():
                child.kill()

    result = stack.run(progress=kill_worker)
    assert not result.success
    assert result.error is not None and "mpc worker process died" in result.error
    assert 100 <= result.ticks_run < 500
    assert multiprocessing.active_children() == []
