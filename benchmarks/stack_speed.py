"""Where a whole stack's time goes: per-part wall time per simulated second, and the RTF.

    python benchmarks/stack_speed.py CONFIG [--seconds S] [--set key=value ...] [--json FILE]

Runs CONFIG for ``--seconds`` of simulated time (default: the config's
duration) and splits the loop's wall time into

* ``planner``, ``mpc``, ``wbc``: the layers' ``step`` calls (the loop's own
  ``solve_times_s``); with ``schedule.parallel: [mpc]`` the MPC steps in its
  worker process and ``mpc (loop waits)`` is the time the loop blocked for it;
* ``sim layer (Python)``: the simulator's ``step`` less MuJoCo's physics,
  i.e. actuation, external forces, contact measurement, the centroidal state
  and the ``RobotState``;
* ``mj_step``: MuJoCo's ``mj_step2`` + ``mj_step1`` themselves (timed by
  wrapping the two functions the backend calls);
* ``other``: the rest of the loop (holds, fault injector, recorder, pacing).

Prints a Markdown table and, with ``--json``, writes the figures. Pin it to
one core (``taskset -c 0``) to compare runs.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, Callable

import mujoco

from layered_locomotion.config.stack import load_config
from layered_locomotion.scheduler import build_stack
from layered_locomotion.scheduler.worker import LayerWorker


class Stopwatch:
    """Accumulated wall time and call count of the functions it wraps."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0

    def wrap(self, function: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            began = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - began
                self.calls += 1

        return timed


def measure(config_path: str, *, seconds: float | None, overrides: list[str]) -> dict[str, Any]:
    """Run the stack once and return the per-part figures."""
    if seconds is not None:
        overrides = [*overrides, f"schedule.duration_s={seconds}"]
    config = load_config(config_path, overrides=overrides)
    stack = build_stack(config)
    physics, waiting = Stopwatch(), Stopwatch()
    originals = mujoco.mj_step1, mujoco.mj_step2, LayerWorker.collect
    # The backend looks the functions up on the module at each call.
    mujoco.mj_step1, mujoco.mj_step2 = physics.wrap(mujoco.mj_step1), physics.wrap(mujoco.mj_step2)
    LayerWorker.collect = waiting.wrap(LayerWorker.collect)
    try:
        result = stack.run()
    finally:
        mujoco.mj_step1, mujoco.mj_step2, LayerWorker.collect = originals
    sim_s = result.sim_time_s
    if sim_s <= 0:
        raise SystemExit(f"the run simulated nothing: {result.error}")
    parallel = "mpc" in config.schedule.parallel
    layer_s = {layer: sum(times) for layer, times in result.solve_times_s.items()}
    parts: dict[str, tuple[float, int]] = {"planner": (layer_s["planner"], result.call_counts["planner"])}
    if parallel:
        parts["mpc (loop waits)"] = (waiting.seconds, waiting.calls)
    else:
        parts["mpc"] = (layer_s["mpc"], result.call_counts["mpc"])
    parts["wbc"] = (layer_s["wbc"], result.call_counts["wbc"])
    parts["sim layer (Python)"] = (layer_s["sim"] - physics.seconds, result.call_counts["sim"])
    parts["mj_step"] = (physics.seconds, result.call_counts["sim"])
    parts["other"] = (result.wall_time_s - sum(seconds for seconds, _ in parts.values()), result.ticks_run)
    table = {
        name: {
            "ms_per_sim_s": 1e3 * spent / sim_s,
            "us_per_call": 1e6 * spent / calls if calls else None,
            "calls": calls,
            "share": spent / result.wall_time_s,
        }
        for name, (spent, calls) in parts.items()
    }
    if parallel:
        table["mpc (in its worker)"] = {
            "ms_per_sim_s": 1e3 * layer_s["mpc"] / sim_s,
            "us_per_call": 1e6 * layer_s["mpc"] / max(1, result.call_counts["mpc"]),
            "calls": result.call_counts["mpc"],
            "share": None,  # overlaps the loop's time
        }
    return {
        "config": config_path,
        "overrides": overrides,
        "sim_time_s": sim_s,
        "wall_time_s": result.wall_time_s,
        "real_time_factor": result.real_time_factor,
        "success": result.success,
        "error": result.error,
        "rates_hz": {layer: config.schedule.rate_hz(layer) for layer in ("planner", "mpc", "wbc", "sim")},
        "parallel": list(config.schedule.parallel),
        "parts": table,
    }


def markdown(figures: dict[str, Any]) -> str:
    lines = [
        f"{figures['config']} {' '.join(figures['overrides'])}: {figures['sim_time_s']:g} s simulated in "
        f"{figures['wall_time_s']:.2f} s, real_time_factor {figures['real_time_factor']:.2f}, "
        f"success {figures['success']}",
        "",
        "| part | ms per simulated s | µs a call | calls | share |",
        "|---|---|---|---|---|",
    ]
    for name, row in figures["parts"].items():
        per_call = f"{row['us_per_call']:.1f}" if row["us_per_call"] is not None else "-"
        share = f"{100 * row['share']:.0f} %" if row["share"] is not None else "(overlapped)"
        lines.append(f"| {name} | {row['ms_per_sim_s']:.1f} | {per_call} | {row['calls']} | {share} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("config")
    parser.add_argument("--seconds", type=float, default=None, help="simulated duration [s] (default: the config's)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    args = parser.parse_args(argv)
    figures = measure(args.config, seconds=args.seconds, overrides=args.overrides)
    print(markdown(figures))
    if args.json is not None:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0 if figures["success"] else 1


if __name__ == "__main__":
    sys.exit(main())
