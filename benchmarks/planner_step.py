"""Time the planner's step on the states of a recorded run.

    python benchmarks/planner_step.py [CONFIG] [--seconds S] [--set key=value ...] [--repeats N]
                                      [--states FILE] [--profile]

Runs CONFIG (default: the main demo, configs/aliengo_trot.yaml) for
``--seconds`` of simulated time (default 6) and records the measured state
the planner gets at each of its calls. Those states are then replayed, in
order, through a fresh planner built from the same config (``--repeats``
times, each from its reset), each ``step`` timed alone. The replay's plans
are compared with the run's own (footholds, swing ends and tops): with the
same code they are the same, the planner depending only on the states it is
given. ``--states FILE`` keeps the recording (pickle): an existing FILE is
replayed instead of running the stack, so a changed planner is timed on the
same states and its plans compared with the recorded ones. Prints JSON:
calls, median, p99 and mean wall time [µs] per call over all repeats, the
median and p99 of the thread's CPU time per call (less sensitive to other
jobs on the core), the number of
calls whose plan differs from the recorded one, and the run's success.
``--profile`` prints cProfile's top functions of one more replay to stderr.
Pin it to one core (``taskset -c 0``) to compare runs.
"""

from __future__ import annotations

import argparse
import copy
import cProfile
import json
import pickle
import pstats
import sys
import time
from pathlib import Path

import numpy as np

from layered_locomotion.config.stack import load_config
from layered_locomotion.scheduler import build_stack
from layered_locomotion.scheduler.loop import build_layer


def record(config) -> tuple[object, list[tuple[object, int, float]], list[object], bool]:
    """Run ``config``: the planner's initial state, its ``(state, tick, time)``
    calls, its outputs, and the run's success."""
    stack = build_stack(config)
    planner = stack.planner
    calls, outputs, initial = [], [], []
    reset, step = planner.reset, planner.step

    def recording_reset(*, initial_state):
        initial.append(copy.deepcopy(initial_state))
        return reset(initial_state=initial_state)

    def recording_step(state, *, tick, time):
        calls.append((copy.deepcopy(state), tick, time))
        output = step(state, tick=tick, time=time)
        outputs.append(output)
        return output

    planner.reset, planner.step = recording_reset, recording_step
    result = stack.run()
    return initial[0], calls, outputs, bool(result.success)


def fingerprint(output) -> np.ndarray:
    """The placements' positions and the swings' end points of a plan, flat."""
    values = []
    for name in sorted(output.contact_plan.phases):
        for phase in output.contact_plan.phases[name]:
            values.extend(phase.position)
    for name in sorted(output.swing_trajectories):
        swing = output.swing_trajectories[name]
        values.extend([*swing.start, *swing.end, swing.top])
    return np.array(values, float)


def replay(config, initial_state, calls) -> tuple[list[float], list[float], list[object]]:
    """Wall and CPU times [s] of each step, and the outputs, of a fresh
    planner on the recorded calls."""
    planner = build_layer(config, "planner", rng=np.random.default_rng(config.schedule.seed))
    planner.reset(initial_state=initial_state)
    wall, cpu, outputs = [], [], []
    for state, tick, now in calls:
        began, began_cpu = time.perf_counter(), time.thread_time()
        output = planner.step(state, tick=tick, time=now)
        cpu.append(time.thread_time() - began_cpu)
        wall.append(time.perf_counter() - began)
        outputs.append(output)
    return wall, cpu, outputs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("config", nargs="?", default="configs/aliengo_trot.yaml")
    parser.add_argument("--seconds", type=float, default=6.0, help="simulated duration of the recorded run [s]")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--repeats", type=int, default=5, help="replays of the recorded calls")
    parser.add_argument("--states", type=Path, default=None, help="recording to replay, or to write")
    parser.add_argument("--profile", action="store_true", help="cProfile one more replay (stderr)")
    args = parser.parse_args(argv)
    config = load_config(args.config, overrides=[*args.overrides, f"schedule.duration_s={args.seconds}"])
    if args.states is not None and args.states.exists():
        with args.states.open("rb") as file:
            initial_state, calls, recorded, success = pickle.load(file)
    else:
        initial_state, calls, live, success = record(config)
        recorded = [fingerprint(output) for output in live]
        if args.states is not None:
            with args.states.open("wb") as file:
                pickle.dump((initial_state, calls, recorded, success), file)
    times: list[float] = []
    cpu_times: list[float] = []
    differing = 0
    for _ in range(args.repeats):
        spent, spent_cpu, outputs = replay(config, initial_state, calls)
        times.extend(spent)
        cpu_times.extend(spent_cpu)
        differing = sum(
            not np.array_equal(made, fingerprint(replayed)) for made, replayed in zip(recorded, outputs, strict=True)
        )
    if args.profile:
        profiler = cProfile.Profile()
        profiler.enable()
        replay(config, initial_state, calls)
        profiler.disable()
        pstats.Stats(profiler, stream=sys.stderr).sort_stats("cumulative").print_stats(25)
    micro, cpu_micro = 1e6 * np.array(times), 1e6 * np.array(cpu_times)
    print(
        json.dumps(
            {
                "config": args.config,
                "overrides": args.overrides,
                "sim_time_s": args.seconds,
                "calls": len(calls),
                "repeats": args.repeats,
                "median_us": float(np.median(micro)),
                "p99_us": float(np.percentile(micro, 99)),
                "mean_us": float(np.mean(micro)),
                "cpu_median_us": float(np.median(cpu_micro)),
                "cpu_p99_us": float(np.percentile(cpu_micro, 99)),
                "plans_differing_from_recorded": differing,
                "run_success": success,
            },
            indent=2,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
