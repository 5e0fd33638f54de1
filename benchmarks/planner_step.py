"""Time the planner's step on the states of a recorded run.

    python benchmarks/planner_step.py [CONFIG] [--seconds S] [--set key=value ...] [--repeats N]
                                      [--states FILE] [--baseline COMMIT] [--profile]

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

``--baseline COMMIT`` builds a second planner from the planner modules of git
commit COMMIT (``BASELINE_MODULES`` of ``layered_locomotion.planning``; the
rest of the package is this tree's) and steps it in the same replay, call by
call alternating with this one, so that both see the same load on the core:
the JSON then has the baseline's figures, the ratios of this code's medians to
the baseline's, the median and p99 over the calls of each call's least time
over the repeats (what it costs without the interruptions of other jobs), and
the number of calls whose whole output (every phase, the CoM reference and
the swings sampled over the horizon) is not bit for bit the baseline's. ``--profile`` prints cProfile's top functions of one more replay to stderr.
Pin it to one core (``taskset -c 0``) to compare runs.
"""

from __future__ import annotations

import argparse
import copy
import cProfile
import importlib.util
import json
import pickle
import pstats
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from layered_locomotion.config.stack import load_config
from layered_locomotion.scheduler import build_stack
from layered_locomotion.scheduler.loop import build_layer, layer_context

BASELINE_MODULES = ("gait", "footholds", "swing", "velocity_reference", "gait_planner")
"""Modules of ``layered_locomotion.planning`` taken from the baseline commit, dependencies first."""

SAMPLES = 41
"""Times over the planning horizon at which :func:`full_output` samples the trajectories."""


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


def full_output(output, *, horizon_s: float) -> np.ndarray:
    """Every number of a plan, flat: each phase's times, position and
    rotation, the corners, the CoM reference (position, velocity,
    acceleration, heading, yaw rate, pitch) and each swing (times, position,
    velocity, acceleration) at ``SAMPLES`` times over ``horizon_s`` [s] from
    the plan's first swing or phase start."""
    plan, values = output.contact_plan, [float(output.tick)]
    for name in sorted(plan.phases):
        values.extend(np.ravel(plan.corners[name]))
        for phase in plan.phases[name]:
            values.extend([phase.start_time, phase.end_time, *phase.position, *np.ravel(phase.rotation)])
    reference = output.com_trajectory
    times = reference.start_time + np.linspace(-0.05, horizon_s, SAMPLES)
    sampled = reference.sample(times)
    for array in (sampled.com_position, sampled.com_velocity, sampled.com_acceleration):
        values.extend(np.ravel(array))
    for time_ in times.tolist():
        values.extend([reference.heading_at(time_), reference.yaw_rate_at(time_), reference.pitch_at(time_)])
    for name in sorted(output.swing_trajectories):
        swing = output.swing_trajectories[name]
        values.extend([swing.start_time, swing.end_time])
        for time_ in np.linspace(swing.start_time - 0.01, swing.end_time + 0.01, SAMPLES).tolist():
            sample = swing.sample(time_)
            values.extend([*sample.position, *sample.velocity, *sample.acceleration])
    return np.array(values, float)


def baseline_planner_class(commit: str) -> type:
    """The ``GaitPlanner`` class of git ``commit``: its ``BASELINE_MODULES``
    loaded from the commit under their own names, then taken out of
    ``sys.modules`` again (the loaded modules keep what they imported)."""
    package = "layered_locomotion.planning"
    root = Path(__file__).resolve().parent.parent
    sources = {}
    for module in BASELINE_MODULES:
        shown = subprocess.run(
            ["git", "-C", str(root), "show", f"{commit}:src/layered_locomotion/planning/{module}.py"],
            capture_output=True,
            text=True,
            check=False,
        )
        if shown.returncode != 0:
            raise SystemExit(f"--baseline {commit}: {shown.stderr.strip()}")
        sources[module] = shown.stdout
    saved = {module: sys.modules.get(f"{package}.{module}") for module in BASELINE_MODULES}
    folder = Path(tempfile.mkdtemp(prefix=f"planner_{commit[:12]}_"))
    try:
        for module, source in sources.items():
            name = f"{package}.{module}"
            path = folder / f"{module}.py"
            path.write_text(source)
            spec = importlib.util.spec_from_file_location(name, path)
            loaded = importlib.util.module_from_spec(spec)
            sys.modules[name] = loaded
            spec.loader.exec_module(loaded)
        return sys.modules[f"{package}.gait_planner"].GaitPlanner
    finally:
        shutil.rmtree(folder, ignore_errors=True)
        for module, kept in saved.items():
            if kept is None:
                sys.modules.pop(f"{package}.{module}", None)
            else:
                sys.modules[f"{package}.{module}"] = kept


def build_planner(config, planner_class: type | None = None):
    """A planner of ``config`` (of ``planner_class`` if given, with the same context)."""
    rng = np.random.default_rng(config.schedule.seed)
    if planner_class is None:
        return build_layer(config, "planner", rng=rng)
    return planner_class(config.planner, layer_context(config, "planner", rng))


def replay_pair(config, initial_state, calls, baseline: type) -> tuple[list[float], list[float], int]:
    """Wall times [s] of each step of this planner and of one of class
    ``baseline``, stepped alternately on the recorded calls (which goes first
    alternates too), and the number of calls whose outputs differ
    (:func:`full_output`)."""
    planners = [build_planner(config), build_planner(config, baseline)]
    for planner in planners:
        planner.reset(initial_state=initial_state)
    wall: list[list[float]] = [[], []]
    differing = 0
    for index, (state, tick, now) in enumerate(calls):
        outputs = [None, None]
        for which in (0, 1) if index % 2 == 0 else (1, 0):
            began = time.perf_counter()
            outputs[which] = planners[which].step(state, tick=tick, time=now)
            wall[which].append(time.perf_counter() - began)
        horizon = config.planner.horizon_s
        made, reference = (full_output(output, horizon_s=horizon) for output in outputs)
        differing += not (made.shape == reference.shape and np.array_equal(made, reference, equal_nan=True))
    return wall[0], wall[1], differing


def replay(config, initial_state, calls) -> tuple[list[float], list[float], list[object]]:
    """Wall and CPU times [s] of each step, and the outputs, of a fresh
    planner on the recorded calls."""
    planner = build_planner(config)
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
    parser.add_argument("--baseline", metavar="COMMIT", default=None, help="time the planner of COMMIT side by side")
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
    report = {}
    if args.baseline is not None:
        baseline = baseline_planner_class(args.baseline)
        mine, theirs, baseline_differing = [], [], 0
        for _ in range(args.repeats):
            spent, spent_baseline, differ = replay_pair(config, initial_state, calls, baseline)
            mine.extend(spent)
            theirs.extend(spent_baseline)
            baseline_differing = differ
        mine_us, theirs_us = 1e6 * np.array(mine), 1e6 * np.array(theirs)
        # Each call's least time over the repeats: what it costs without the
        # interruptions another job on the core makes.
        least_mine = np.min(mine_us.reshape(args.repeats, -1), axis=0)
        least_theirs = np.min(theirs_us.reshape(args.repeats, -1), axis=0)
        report = {
            "baseline": args.baseline,
            "side_by_side_median_us": float(np.median(mine_us)),
            "side_by_side_p99_us": float(np.percentile(mine_us, 99)),
            "baseline_median_us": float(np.median(theirs_us)),
            "baseline_p99_us": float(np.percentile(theirs_us, 99)),
            "median_ratio": float(np.median(mine_us) / np.median(theirs_us)),
            "p99_ratio": float(np.percentile(mine_us, 99) / np.percentile(theirs_us, 99)),
            "least_median_us": float(np.median(least_mine)),
            "baseline_least_median_us": float(np.median(least_theirs)),
            "least_median_ratio": float(np.median(least_mine) / np.median(least_theirs)),
            "least_p99_us": float(np.percentile(least_mine, 99)),
            "baseline_least_p99_us": float(np.percentile(least_theirs, 99)),
            "outputs_differing_from_baseline": baseline_differing,
        }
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
                **report,
            },
            indent=2,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
