"""The sim layer's own time per step beside MuJoCo's physics, in µs per step.

    python benchmarks/sim_step.py CONFIG [--seconds S] [--repeats N] [--baseline FILE] [--set key=value ...] [--json FILE]

Runs CONFIG's stack for ``--seconds`` of simulated time (default 1), timing
each simulator step in the loop among the other layers (``... (in the loop)``),
and keeps the commands its simulator received; then replays them on the
simulator alone ``--repeats`` times (MuJoCo is deterministic: the same states
each time; the replay's CoM is checked against the run's log, bit for bit).
Each step is timed in parts:

* ``sim layer``: the simulator's ``step`` less MuJoCo's physics: actuation,
  external forces, contact measurement, centroidal state, the ``RobotState``;
* ``mj_step``: MuJoCo's ``mj_step2`` + ``mj_step1`` themselves (timed by
  wrapping the two functions the backend calls);
* ``hooks`` (replay only): what the scheduler does with each new state on
  every sim step, the fault injector's measurement and the recorder's row.

The medians are what to compare: a step that the OS preempts costs
milliseconds and moves the means.

``--baseline FILE``: another version of ``mujoco_backend.py`` (e.g. ``git show
main:src/layered_locomotion/sim/mujoco_backend.py > /tmp/base.py``; it runs
against this tree's other modules) whose simulator is built from the same
config: run in the same stack right after this one's run, and in the replay
stepped in the same loop, alternating step by step with this one, so that
both see the same load; its replayed states are checked to be this one's.

Prints the median and mean per step of each, over all repeats. Pin it to one
core (``taskset -c 0``); ``sim layer`` against ``mj_step`` in one run tells
how the layer compares with the physics under the same load.
"""

from __future__ import annotations

import argparse
import importlib.util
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
from layered_locomotion.scheduler.loop import layer_context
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

    def __enter__(self) -> PhysicsClock:
        # The backend looks the functions up on the module at each call.
        mujoco.mj_step1, mujoco.mj_step2 = (self._timed(f) for f in self._originals)
        return self

    def __exit__(self, *exc: object) -> None:
        mujoco.mj_step1, mujoco.mj_step2 = self._originals

    def take(self) -> float:
        seconds, self.seconds = self.seconds, 0.0
        return seconds


def baseline_simulator(path: Path, config: Any) -> Any:
    """The simulator of the ``mujoco_backend.py`` at ``path``, built for ``config``."""
    spec = importlib.util.spec_from_file_location("baseline_mujoco_backend", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"cannot load {path}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    rng = np.random.default_rng(config.schedule.seed)
    return module.MujocoSimulator(config.sim, layer_context(config, "sim", rng))


class Replay:
    """One simulator replaying the commands, with the per-step times of its parts [s]."""

    def __init__(self, sim: Any, *, config: Any, repeats: int, steps: int) -> None:
        self.sim, self.config = sim, config
        self.layer, self.physics, self.hooks = (np.empty((repeats, steps)) for _ in range(3))
        self.coms: list[np.ndarray] = []

    def reset(self, plan: Any) -> None:
        schedule = self.config.schedule
        self.injector = FaultInjector(self.config.scenario.faults, seed=schedule.seed)
        self.recorder = Recorder(base_dt=schedule.base_dt)
        self.recorder.record(self.sim.reset(plan=plan), None, None)

    def step(self, mj: PhysicsClock, repeat: int, index: int, command: WbcCommand, tick: int, now: float) -> None:
        clock = time.perf_counter
        mj.take()
        began = clock()
        state = self.sim.step(command, tick=tick, time=now)
        stepped = clock()
        self.injector.measure(state)
        self.recorder.record(state, None, None, command)
        done = clock()
        self.physics[repeat, index] = mj.take()
        self.layer[repeat, index] = stepped - began - self.physics[repeat, index]
        self.hooks[repeat, index] = done - stepped

    def finish(self) -> None:
        self.coms.append(self.recorder.arrays()["com"])
        self.sim.close()

    def parts(self) -> dict[str, dict[str, float]]:
        parts = {"sim layer": self.layer, "mj_step": self.physics, "hooks (fault injector + recorder)": self.hooks}
        return {
            name: {"median_us": 1e6 * float(np.median(t)), "mean_us": 1e6 * float(np.mean(t))}
            for name, t in parts.items()
        }


class LoopTimer:
    """Per-step times [s] of a simulator's ``step`` in a stack's own run: the
    layer (less the physics) and the physics."""

    def __init__(self, sim: Any, clock: PhysicsClock) -> None:
        self.layer: list[float] = []
        self.physics: list[float] = []
        step = sim.step

        def timed(*args: Any, **kwargs: Any) -> Any:
            clock.take()
            began = time.perf_counter()
            state = step(*args, **kwargs)
            spent, physics = time.perf_counter() - began, clock.take()
            self.layer.append(spent - physics)
            self.physics.append(physics)
            return state

        self.sim = sim
        sim.step = timed  # on the instance: the loop calls stack.sim.step

    def remove(self) -> None:
        """Leave the simulator's ``step`` as it was."""
        del self.sim.step

    def parts(self) -> dict[str, dict[str, float]]:
        return {
            f"{name} (in the loop)": {"median_us": 1e6 * float(np.median(t)), "mean_us": 1e6 * float(np.mean(t))}
            for name, t in (("sim layer", self.layer), ("mj_step", self.physics))
        }


def measure(
    config_path: str, *, seconds: float, repeats: int, overrides: list[str], baseline: Path | None = None
) -> dict[str, Any]:
    """Run, replay and time; the figures in µs per step."""
    overrides = [*overrides, f"schedule.duration_s={seconds}"]
    config = load_config(config_path, overrides=overrides)
    commands = CommandLog()
    stack = build_stack(config, hooks=[commands])
    with PhysicsClock() as mj:
        in_loop = {"this": LoopTimer(stack.sim, mj)}
        result = stack.run()
        if baseline is not None:  # the same stack with the baseline's simulator, run next
            other = build_stack(config)
            other.sim = baseline_simulator(baseline, config)
            in_loop["baseline"] = LoopTimer(other.sim, mj)
            other.run()
    for timer in in_loop.values():
        timer.remove()
    if not commands.steps:
        raise SystemExit(f"the run made no simulator step: {result.error}")
    count = len(commands.steps)
    replays = {"this": Replay(stack.sim, config=config, repeats=repeats, steps=count)}
    if baseline is not None:
        replays["baseline"] = Replay(baseline_simulator(baseline, config), config=config, repeats=repeats, steps=count)
    order = list(replays.values())
    with PhysicsClock() as mj:
        for repeat in range(repeats):
            for replay in order:
                replay.reset(stack.planner.initial_plan())
            for index, (command, tick, now) in enumerate(commands.steps):
                for replay in order if index % 2 else order[::-1]:  # each goes first every other step
                    replay.step(mj, repeat, index, command, tick, now)
            for replay in order:
                replay.finish()
    logged = result.log["com"]
    identical = all(np.array_equal(com, logged[: len(com)]) for replay in order for com in replay.coms)
    parts = {name: {**in_loop[name].parts(), **replay.parts()} for name, replay in replays.items()}
    return {
        "config": config_path,
        "overrides": overrides,
        "steps": count,
        "repeats": repeats,
        "replay_identical": identical,
        "parts": parts["this"],
        "baseline": None if baseline is None else {"file": str(baseline), "parts": parts["baseline"]},
    }


def markdown(figures: dict[str, Any]) -> str:
    title = (
        f"{figures['config']} {' '.join(figures['overrides'])}: {figures['steps']} steps replayed "
        f"{figures['repeats']}×, replays identical to the run: {figures['replay_identical']}"
    )
    lines = [
        title,
        "",
        "| part | µs a step (median) | µs a step (mean) |",
        "|---|---|---|",
    ]
    for name, row in figures["parts"].items():
        lines.append(f"| {name} | {row['median_us']:.1f} | {row['mean_us']:.1f} |")
    if figures["baseline"] is not None:
        for name, row in figures["baseline"]["parts"].items():
            lines.append(f"| baseline: {name} | {row['median_us']:.1f} | {row['mean_us']:.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("config")
    parser.add_argument("--seconds", type=float, default=1.0, help="simulated duration of the run [s]")
    parser.add_argument("--repeats", type=int, default=3, help="replays of the run's commands")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--baseline", type=Path, default=None, help="a mujoco_backend.py to time alongside")
    parser.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    args = parser.parse_args(argv)
    if args.seconds <= 0 or args.repeats < 1:
        parser.error("--seconds must be > 0 and --repeats >= 1")
    figures = measure(
        args.config, seconds=args.seconds, repeats=args.repeats, overrides=args.overrides, baseline=args.baseline
    )
    print(markdown(figures))
    if args.json is not None:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0 if figures["replay_identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
