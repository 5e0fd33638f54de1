"""The sim layer's own time per step beside MuJoCo's physics, in µs per step.

    python benchmarks/sim_step.py CONFIG [--seconds S] [--repeats N] [--set key=value ...] [--json FILE]

Runs CONFIG's stack for ``--seconds`` of simulated time (default 1) and keeps
the commands its simulator received, then replays them on the simulator alone
``--repeats`` times (MuJoCo is deterministic: the same states each time; the
replay's CoM is checked against the run's log, bit for bit). Each replayed
step is timed in three parts:

* ``sim layer``: the simulator's ``step`` less MuJoCo's physics: actuation,
  external forces, contact measurement, centroidal state, the ``RobotState``;
* ``mj_step``: MuJoCo's ``mj_step2`` + ``mj_step1`` themselves (timed by
  wrapping the two functions the backend calls);
* ``hooks``: what the scheduler does with each new state on every sim step,
  the fault injector's measurement and the recorder's row.

Prints the median and mean per step of each, over all repeats. Pin it to one
core (``taskset -c 0``); ``sim layer`` against ``mj_step`` in one run tells
how the layer compares with the physics under the same load.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from layered_locomotion.config.stack import load_config
from layered_locomotion.messages import WbcCommand
from layered_locomotion.scheduler import build_stack
from layered_locomotion.scheduler.faults import FaultInjector
from layered_locomotion.scheduler.hooks import LayerStep, StepHook
from layered_locomotion.scheduler.recorder import Recorder


class CommandLog(StepHook):
    """The commands the simulator receives, with their tick and time."""

    def __init__(self) -> None:
        self.steps: list[tuple[WbcCommand, int, float]] = []

    def before_layer(self, step: LayerStep) -> None:
        if step.layer == "sim":
            assert step.command is not None
            self.steps.append((step.command, step.tick, step.time))


class PhysicsClock:
    """Wall time spent in ``mj_step1`` / ``mj_step2`` since the last :meth:`take`."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._originals = mujoco.mj_step1, mujoco.mj_step2

    def _timed(self, function):
        def timed(*args):
            began = time.perf_counter()
            function(*args)
            self.seconds += time.perf_counter() - began

        return timed

    def __enter__(self) -> "PhysicsClock":
        # The backend looks the functions up on the module at each call.
        mujoco.mj_step1, mujoco.mj_step2 = (self._timed(f) for f in self._originals)
        return self

    def __exit__(self, *exc: object) -> None:
        mujoco.mj_step1, mujoco.mj_step2 = self._originals

    def take(self) -> float:
        seconds, self.seconds = self.seconds, 0.0
        return seconds


def measure(config_path: str, *, seconds: float, repeats: int, overrides: list[str]) -> dict[str, Any]:
    """Run, replay and time; the figures in µs per step."""
    overrides = [*overrides, f"schedule.duration_s={seconds}"]
    config = load_config(config_path, overrides=overrides)
    commands = CommandLog()
    stack = build_stack(config, hooks=[commands])
    result = stack.run()
    if not commands.steps:
        raise SystemExit(f"the run made no simulator step: {result.error}")
    sim, schedule = stack.sim, config.schedule
    layer, physics, hooks = (np.empty((repeats, len(commands.steps))) for _ in range(3))
    identical = True
    clock = time.perf_counter
    with PhysicsClock() as mj:
        for repeat in range(repeats):
            injector = FaultInjector(config.scenario.faults, seed=schedule.seed)
            recorder = Recorder(base_dt=schedule.base_dt)
            recorder.record(sim.reset(plan=stack.planner.initial_plan()), None, None)
            mj.take()
            for index, (command, tick, now) in enumerate(commands.steps):
                began = clock()
                state = sim.step(command, tick=tick, time=now)
                stepped = clock()
                injector.measure(state)
                recorder.record(state, None, None, command)
                done = clock()
                physics[repeat, index] = mj.take()
                layer[repeat, index] = stepped - began - physics[repeat, index]
                hooks[repeat, index] = done - stepped
            replayed = recorder.arrays()["com"]
            identical &= bool(np.array_equal(replayed, result.log["com"][: len(replayed)]))
    sim.close()
    parts = {"sim layer": layer, "mj_step": physics, "hooks (fault injector + recorder)": hooks}
    return {
        "config": config_path,
        "overrides": overrides,
        "steps": len(commands.steps),
        "repeats": repeats,
        "replay_identical": identical,
        "parts": {
            name: {"median_us": 1e6 * float(np.median(t)), "mean_us": 1e6 * float(np.mean(t))}
            for name, t in parts.items()
        },
    }


def markdown(figures: dict[str, Any]) -> str:
    lines = [
        f"{figures['config']} {' '.join(figures['overrides'])}: {figures['steps']} steps replayed "
        f"{figures['repeats']}×, replay identical to the run: {figures['replay_identical']}",
        "",
        "| part | µs a step (median) | µs a step (mean) |",
        "|---|---|---|",
    ]
    for name, row in figures["parts"].items():
        lines.append(f"| {name} | {row['median_us']:.1f} | {row['mean_us']:.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("config")
    parser.add_argument("--seconds", type=float, default=1.0, help="simulated duration of the run [s]")
    parser.add_argument("--repeats", type=int, default=3, help="replays of the run's commands")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    args = parser.parse_args(argv)
    if args.seconds <= 0 or args.repeats < 1:
        parser.error("--seconds must be > 0 and --repeats >= 1")
    figures = measure(args.config, seconds=args.seconds, repeats=args.repeats, overrides=args.overrides)
    print(markdown(figures))
    if args.json is not None:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0 if figures["replay_identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
