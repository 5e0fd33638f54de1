"""The paper's humanoid experiments (§IV-B): walking with a box, a growing
payload and pushes, for each MPC variant.

Every case is one run of the robot's walking config (``configs/ergocub_walk.yaml``
or ``configs/g1_walk.yaml``) with its scenario changed as :data:`SCENARIOS`
says; the stable variant is the config itself, the nominal the same stack
with ``mpc.kind: nominal``. The scenarios:

* ``box_speeds``: the config's box (fixed payload), no push, at the config's
  ``forward_speed`` and at 0.7 times it (two cases);
* ``growing_payload``: the box grows linearly from :data:`GROWTH_START_KG` to
  :data:`GROWTH_FINAL_KG` over the walk, and the config's lateral push comes
  after it has reached its final mass, towards the end of the walk (the
  paper's person fills the box with plates, then pulls the robot sideways);
* ``pushes``: no box, three lateral pushes of 60, 80 and 100 N (0.1 s each)
  in one walk, each in the double support before a right step, as the
  config's push.

A case *succeeds* when the run completes without a fall and every planned
step lands (``walking.steps_completed``); ``within_paper`` adds the paper's
figures: foothold error at most :data:`FOOTHOLD_BOUND_M` and ``‖h_ang‖/m`` at
most :data:`MOMENTUM_BOUND`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from layered_locomotion.config.stack import StackConfig, apply_overrides, config_from_dict, read_yaml, with_kind
from layered_locomotion.exceptions import ConfigError, ModelError
from layered_locomotion.experiments.campaign import json_safe
from layered_locomotion.experiments.common import CaseProgress, format_table, run_parallel
from layered_locomotion.experiments.provenance import provenance, source_root

ROBOT_CONFIGS: dict[str, str] = {"ergocub": "configs/ergocub_walk.yaml", "g1": "configs/g1_walk.yaml"}
"""Robot -> its walking config, relative to the working directory or the source checkout."""
VARIANTS = ("nominal", "stable")
SLOW_FACTOR = 0.7  # the slow walk's speed over the fast one's (paper §IV-B)
GROWTH_START_KG = 1.0  # the box before plates go in [kg]
GROWTH_FINAL_KG = 6.0  # paper: "up to 6 kg" [kg]
GROWTH_WINDOW_S = (2.0, 7.6)  # the mass grows over [start, stop] [s] (steps 1-9 of the 12)
LATE_PUSH_S = 8.5  # the growing-payload case's push: the config's phase (0.1 s into a double support), near the end
PUSH_FORCES_N = (60.0, 80.0, 100.0)
PUSH_TIMES_S = (2.9, 4.3, 5.7)  # 0.1 s into the double supports before right steps (the config's 4.3 s and two periods around)
PUSH_DURATION_S = 0.1
FOOTHOLD_BOUND_M = 0.055  # paper: foothold error at most 0.055 m
MOMENTUM_BOUND = 0.3  # paper: ‖h_ang‖/m below 0.3 [m²/s]


@dataclass(frozen=True)
class HumanoidCase:
    """One run: ``scenario`` at ``speed`` [m/s] with ``variant``'s MPC.

    Attributes:
        name: the case's directory name under ``--out``.
        scenario: a key of :data:`SCENARIOS`.
        speed: the walk's forward speed [m/s].
        variant: ``nominal`` or ``stable``.
        robot: a key of :data:`ROBOT_CONFIGS`.
        config: the whole stack, as a mapping (picklable for worker processes).
    """

    name: str
    scenario: str
    speed: float
    variant: str
    robot: str
    config: Mapping[str, Any]

    def __str__(self) -> str:
        return self.name


def _box_speeds(data: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    speed = float(data["planner"]["forward_speed"])
    cases = []
    for label, value in (("fast", speed), ("slow", SLOW_FACTOR * speed)):
        case = _copy(data)
        case["planner"]["forward_speed"] = value
        case["scenario"]["pushes"] = []
        cases.append((label, case))
    return cases


def _growing_payload(data: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    case = _copy(data)
    scenario = case["scenario"]
    start, stop = GROWTH_WINDOW_S
    scenario["payload"] = {
        **scenario["payload"], "mass": GROWTH_START_KG,
        "growth": {"final_mass": GROWTH_FINAL_KG, "start_s": start, "duration_s": stop - start},
    }
    scenario["pushes"] = [{**push, "start_s": LATE_PUSH_S} for push in scenario.get("pushes", [])[:1]]
    return [("", case)]


def _pushes(data: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    case = _copy(data)
    scenario = case["scenario"]
    template = scenario["pushes"][0]
    direction = np.asarray(template["force"], dtype=float)
    direction /= np.linalg.norm(direction)
    scenario["payload"] = None
    scenario["pushes"] = [
        {**template, "force": [float(v) for v in force * direction], "start_s": time, "duration_s": PUSH_DURATION_S}
        for force, time in zip(PUSH_FORCES_N, PUSH_TIMES_S)
    ]
    return [("", case)]


SCENARIOS: dict[str, Callable[[dict[str, Any]], list[tuple[str, dict[str, Any]]]]] = {
    "box_speeds": _box_speeds,
    "growing_payload": _growing_payload,
    "pushes": _pushes,
}
"""Scenario -> (the robot's walking config -> its cases as (label, config))."""


def _copy(data: Any) -> Any:
    return json.loads(json.dumps(data))


def robot_config_path(robot: str, *, roots: Sequence[Path] | None = None) -> Path:
    """The walking config of ``robot``, in the working directory or the source checkout."""
    if robot not in ROBOT_CONFIGS:
        raise ConfigError(f"unknown robot {robot!r}; robots are {sorted(ROBOT_CONFIGS)}", path="--robot")
    for root in roots if roots is not None else (Path.cwd(), source_root()):
        path = Path(root) / ROBOT_CONFIGS[robot]
        if path.is_file():
            return path
    raise ConfigError(f"no {ROBOT_CONFIGS[robot]} for robot {robot!r} in the working directory or the source checkout",
                      path="--robot")


def check_robot_model(robot: str) -> None:
    """Fail (:class:`ConfigError`) when ``robot``'s model files cannot be found."""
    from layered_locomotion.testing.models import robot_available

    if not robot_available(robot):
        raise ConfigError(
            f"the {robot} model files were not found (ergoCub lives under ../shared/robots, G1 in the "
            "example-robot-data package); run from the repository root", path="--robot",
        )


def make_cases(
    robot: str, *, variants: Sequence[str] = VARIANTS, scenarios: Sequence[str] = tuple(SCENARIOS),
    overrides: Mapping[str, Sequence[str]] | None = None, config_path: Path | None = None,
) -> list[HumanoidCase]:
    """The cases of ``scenarios`` × ``variants`` for ``robot``, each config
    validated (bad input fails here, before any run).

    Args:
        overrides: variant -> ``dotted.key=value`` applied to its cases.
        config_path: the walking config (default :func:`robot_config_path`).
    """
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown or not variants:
        raise ConfigError(f"unknown humanoid variants {unknown}; variants are {list(VARIANTS)}", path="--variants")
    unknown = [s for s in scenarios if s not in SCENARIOS]
    if unknown or not scenarios:
        raise ConfigError(f"unknown humanoid scenarios {unknown}; scenarios are {list(SCENARIOS)}", path="--scenarios")
    base = read_yaml(config_path if config_path is not None else robot_config_path(robot))
    overrides = overrides or {}
    cases: dict[tuple[str, str, str], HumanoidCase] = {}
    for variant in variants:
        # The overrides change the walk the scenarios start from (a --set speed sets both speeds).
        walk = _copy(base)
        if variant == "nominal":  # the same stack; the stable MPC's own options go
            walk["mpc"] = with_kind(walk["mpc"], layer="mpc", kind="nominal")
        walk = apply_overrides(walk, list(overrides.get(variant, ())))
        walk["planner"]["forward_speed"] = config_from_dict(_copy(walk)).planner.forward_speed  # (fails here, named)
        if not walk.get("scenario", {}).get("pushes") or not walk["scenario"].get("payload"):
            raise ConfigError("the scenarios start from the walking config's scenario.payload (the box) and its "
                              "first scenario.pushes entry; it has not both", path="scenario")
        for scenario in scenarios:
            for label, config in SCENARIOS[scenario](walk):
                name = "_".join(part for part in (scenario, label, variant) if part)
                config["name"] = f"{base.get('name', robot)}_{name}"
                config_from_dict(_copy(config))  # validate now
                speed = float(config["planner"]["forward_speed"])
                cases[scenario, label, variant] = HumanoidCase(name, scenario, speed, variant, robot, config)
    return [cases[key] for key in sorted(cases, key=lambda k: (scenarios.index(k[0]), k[1], variants.index(k[2])))]


class Footholds(NamedTuple):
    """Planned and achieved footholds of a walk's steps (world x, y [m]).

    Attributes:
        contacts: the step's foot, per step.
        planned: (n, 2), the last plan's (after any step adjustment).
        achieved: (n, 2), the foot ``SETTLE_S`` after the planned touchdown;
            NaN for a step that did not land within the run.
    """

    contacts: list[str]
    planned: np.ndarray
    achieved: np.ndarray

    @property
    def errors(self) -> np.ndarray:
        """Horizontal distance between planned and achieved footholds [m] (NaN: not landed)."""
        return np.linalg.norm(self.achieved - self.planned, axis=1)


def footholds(log: Mapping[str, np.ndarray], steps: Sequence[Any]) -> Footholds:
    """The :class:`Footholds` of ``steps`` (``PlannedStep``) in ``log``, measured
    as ``walking`` measures them (:mod:`~layered_locomotion.planning.walk_metrics`)."""
    from layered_locomotion.planning.walk_metrics import SETTLE_S

    time = np.asarray(log["time"], dtype=float)
    planned = np.array([step.end[:2] for step in steps], dtype=float).reshape(-1, 2)
    achieved = np.full_like(planned, np.nan)
    for index, step in enumerate(steps):
        settled = step.touchdown_time + SETTLE_S
        if time.size and settled <= time[-1]:
            row = int(np.searchsorted(time, settled))
            if log[f"active/{step.contact}"][row]:
                achieved[index] = log[f"contact/{step.contact}"][row][:2]
    return Footholds([step.contact for step in steps], planned, achieved)


def payload_kg_max(config: StackConfig) -> float:
    """The payload's largest mass over the run [kg] (0 without one)."""
    payload = config.scenario.payload
    return payload.max_mass if payload is not None else 0.0


def push_newton_max(config: StackConfig) -> float:
    """The strongest push [N] (0 without one)."""
    return max((float(np.linalg.norm(push.force)) for push in config.scenario.pushes), default=0.0)


def case_row(case: HumanoidCase, config: StackConfig, summary: Mapping[str, Any], *, steps_planned: int) -> dict[str, Any]:
    """A line of ``results.json`` from the case's ``summary.json`` contents."""
    walking = summary.get("walking", {})
    steps = int(walking.get("steps_completed", 0))
    success = bool(summary["success"] and not summary["fell"] and steps == steps_planned)
    foothold, momentum = walking.get("foothold_error_max_m"), walking.get("angular_momentum_per_mass_max")
    return {
        "case": case.name,
        "scenario": case.scenario,
        "speed": case.speed,
        "variant": case.variant,
        "robot": case.robot,
        "success": success,
        "within_paper": bool(success and foothold is not None and foothold <= FOOTHOLD_BOUND_M
                             and momentum is not None and momentum <= MOMENTUM_BOUND),
        "fell": bool(summary["fell"]),
        "sim_time_s": summary["sim_time_s"],
        "steps_completed": steps,
        "steps_planned": steps_planned,
        "foothold_error_max_m": foothold,
        "foothold_error_mean_m": walking.get("foothold_error_mean_m"),
        "angular_momentum_per_mass_max": momentum,
        "com_error_max_m": walking.get("com_error_max_m"),
        "step_adjustments": walking.get("step_adjustments"),
        "payload_kg_max": payload_kg_max(config),
        "push_newton_max": push_newton_max(config),
        "mpc_constraints": summary.get("mpc_constraints", {}),
        "mpc_solve_ms_median": summary.get("median_solve_ms", {}).get("mpc"),
        "real_time_factor": summary.get("real_time_factor"),
    }


@dataclass(frozen=True)
class CaseJob:
    """A case and where and how to write it (picklable for worker processes).

    Attributes:
        case: what to run. out_dir: the experiment's directory.
        plots: write the PNGs. video: record ``video.mp4``. quiet: no progress lines.
    """

    case: HumanoidCase
    out_dir: Path
    plots: bool = True
    video: bool = False
    quiet: bool = False

    def __str__(self) -> str:
        return self.case.name


def run_case(job: CaseJob) -> dict[str, Any]:
    """Run one case and write ``DIR/<case>/`` (``summary.json``, ``config.yaml``,
    the run's time series and plots, ``footholds.png``); returns its row."""
    from layered_locomotion.config import dump_config
    from layered_locomotion.output import write_run
    from layered_locomotion.robots.limbs import robot_joint_groups
    from layered_locomotion.scheduler import build_stack

    case, out_dir, plots, video, quiet = job.case, job.out_dir, job.plots, job.video, job.quiet
    data = _copy(case.config)
    case_dir = out_dir / case.name
    case_dir.mkdir(parents=True, exist_ok=True)
    if video:
        data["sim"]["video_path"] = str(case_dir / "video.mp4")
    config = config_from_dict(data)
    (case_dir / "config.yaml").write_text(dump_config(config))
    stack = build_stack(config)
    result = stack.run(progress=None if quiet else CaseProgress("humanoid", case))
    summary = result.summary()
    summary["config"] = str(case_dir / "config.yaml")
    title = f"{case.robot} {case.name}"
    write_run(case_dir, result, summary, plots=plots, mass=config.robot.mass, title=title,
              joint_groups=robot_joint_groups(config.robot))
    steps = stack.planner.pattern.steps if getattr(stack.planner, "pattern", None) is not None else []
    if plots and len(result.log.get("time", ())) > 1:
        plot_footholds(case_dir / "footholds.png", result.log, footholds(result.log, steps), title=title)
    return case_row(case, config, summary, steps_planned=len(steps))


def plot_footholds(path: Path, log: Mapping[str, np.ndarray], feet: Footholds, *, title: str = "") -> None:
    """Top view of the CoM against its reference with the planned and achieved
    footholds, and each step's foothold error against the paper's bound."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (top, errors) = plt.subplots(2, 1, figsize=(10, 7), gridspec_kw={"height_ratios": [2, 1]})
    com, reference = np.asarray(log["com"]), np.asarray(log["com_reference"])
    top.plot(reference[:, 0], reference[:, 1], "k--", lw=0.8, label="CoM reference")
    top.plot(com[:, 0], com[:, 1], color="tab:blue", lw=1.0, label="CoM")
    for index, name in enumerate(sorted(set(feet.contacts))):
        rows = [i for i, contact in enumerate(feet.contacts) if contact == name]
        colour = ("tab:green", "tab:orange")[index % 2]
        top.plot(feet.planned[rows, 0], feet.planned[rows, 1], "s", mfc="none", color=colour, ms=9,
                 label=f"{name} planned")
        top.plot(feet.achieved[rows, 0], feet.achieved[rows, 1], "x", color=colour, ms=7, label=f"{name} achieved")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.legend(fontsize=7, ncol=3, loc="upper left")
    top.grid(alpha=0.3)
    step_numbers = np.arange(1, len(feet.contacts) + 1)
    errors.bar(step_numbers, np.nan_to_num(feet.errors, nan=0.0) * 100.0, color="tab:blue")
    missing = step_numbers[~np.isfinite(feet.errors)]
    if missing.size:
        errors.plot(missing, np.zeros(missing.size), "rv", label="did not land")
    errors.axhline(FOOTHOLD_BOUND_M * 100.0, color="tab:red", ls="--", lw=0.8, label="paper's bound (5.5 cm)")
    errors.set_xlabel("step")
    errors.set_ylabel("foothold error [cm]")
    errors.legend(fontsize=8, loc="upper right")
    errors.grid(alpha=0.3)
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


TABLE_COLUMNS = ["case", "speed", "success", "steps_completed", "foothold_error_max_m",
                 "angular_momentum_per_mass_max", "payload_kg_max", "push_newton_max", "lyapunov_satisfied",
                 "real_time_factor"]


def results_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The printed summary of ``rows``."""
    flat = [{**row, "lyapunov_satisfied": row["mpc_constraints"].get("lyapunov_satisfied_fraction")} for row in rows]
    return format_table(flat, TABLE_COLUMNS)


def run_humanoid(
    out_dir: Path,
    *,
    robot: str = "ergocub",
    variants: Sequence[str] = VARIANTS,
    scenarios: Sequence[str] = tuple(SCENARIOS),
    overrides: Mapping[str, Sequence[str]] | None = None,
    workers: int = 1,
    plots: bool = True,
    video: bool = False,
    quiet: bool = False,
    allow_dirty: bool = False,
    source: Path | None = None,
) -> list[dict[str, Any]]:
    """Run the cases (:func:`make_cases`), write ``DIR/<case>/`` per case,
    ``DIR/results.json`` (``{provenance, robot, overrides, paper, cases}``) and
    ``DIR/table.txt``, print the table (unless ``quiet``) and return the case rows.

    A checkout with uncommitted changes is refused unless ``allow_dirty``
    (:func:`~layered_locomotion.experiments.provenance.provenance`).
    """
    out_dir = Path(out_dir)
    robot_config_path(robot)  # a known robot ...
    check_robot_model(robot)  # ... whose files are here
    cases = make_cases(robot, variants=variants, scenarios=scenarios, overrides=overrides)
    origin = provenance(source, allow_dirty=allow_dirty)
    video = video and _gl_available()
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f"--out {str(out_dir)!r}: cannot write there ({error.strerror or error})") from None
    jobs = [CaseJob(case, out_dir, plots=plots, video=video, quiet=quiet) for case in cases]
    try:
        rows = run_parallel(run_case, jobs, workers=workers, label="humanoid") if not quiet else \
            _run_quietly(jobs, workers=workers)
    except ModelError as error:
        raise ConfigError(f"robot {robot!r}: {error}", path="--robot") from None
    results = {
        "provenance": origin, "robot": robot,
        "overrides": {variant: list((overrides or {}).get(variant, ())) for variant in variants},
        "paper": {"foothold_error_max_m": FOOTHOLD_BOUND_M, "angular_momentum_per_mass_max": MOMENTUM_BOUND},
        "cases": rows,
    }
    (out_dir / "results.json").write_text(json.dumps(json_safe(results), indent=2) + "\n")
    table = results_table(rows)
    (out_dir / "table.txt").write_text(table + "\n")
    if not quiet:
        print(table)
    return rows


def _run_quietly(jobs: Sequence[Any], *, workers: int) -> list[dict[str, Any]]:
    if workers <= 1:
        return [run_case(job) for job in jobs]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(run_case, jobs))


def _gl_available() -> bool:
    """Whether offscreen rendering may start (else a message on stderr: no video)."""
    import sys

    from layered_locomotion.sim.mujoco_video import gl_platform_problem

    reason = gl_platform_problem()
    if reason is not None:
        print(f"no video: {reason} (set MUJOCO_GL=egl or osmesa to record one)", file=sys.stderr)
    return reason is None
