"""Command line: ``layered-locomotion {run,validate,plugins,experiment}``."""

from __future__ import annotations

import argparse
import json
import sys
import traceback
import warnings
from pathlib import Path

from layered_locomotion.exceptions import ConfigError, LayeredLocomotionError


def _load_checked(args: argparse.Namespace, extra: tuple[str, ...] = ()):
    """The config of ``args``, validated and checked short of running."""
    from layered_locomotion.config import load_config
    from layered_locomotion.config.checks import check_config

    config = load_config(args.config, overrides=[*args.set, *extra])
    check_config(config)
    return config


def _cmd_validate(args: argparse.Namespace) -> int:
    config = _load_checked(args)
    from layered_locomotion.registry import LAYERS

    periods = ", ".join(f"{layer} {config.schedule.period_ticks(layer)}" for layer in LAYERS)
    print(f"{args.config}: valid ({config.name}: planner={config.planner.kind}, mpc={config.mpc.kind}, "
          f"wbc={config.wbc.kind}, sim={config.sim.kind}; periods in ticks of "
          f"{config.schedule.base_dt * 1e3:g} ms: {periods})")
    return 0


def _cmd_plugins(args: argparse.Namespace) -> int:
    from layered_locomotion.registry import EXTENSIONS, LAYERS, installed_kinds

    listing = {group: installed_kinds(group) for group in (*LAYERS, *EXTENSIONS)}
    if args.json:
        print(json.dumps(listing))
    else:
        for group, kinds in listing.items():
            print(f"{group:12s} {', '.join(kinds) or '(none)'}")
    return 0


def _progress_bar(done: int, total: int) -> None:
    """A bar redrawn in place on a terminal; into a file or pipe, one line per 10 %."""
    if not sys.stderr.isatty():
        step = max(1, total // 10)
        if done == total or (done // step) != ((done - 1) // step):
            print(f"progress: {100 * done / total:5.1f} %", file=sys.stderr, flush=True)
        return
    width = 30
    filled = int(width * done / total)
    print(f"\r[{'#' * filled}{'.' * (width - filled)}] {100 * done / total:5.1f} %", end="", file=sys.stderr, flush=True)
    if done == total:
        print(file=sys.stderr)


def _unwritable_reason(path: Path) -> str | None:
    """Why a file cannot be written at ``path`` (None if it can): tried for real,
    since permission bits say little (root, read-only mounts, /proc)."""
    if path.is_dir():
        return "is a directory"
    existed = path.exists()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "ab"):
            pass
    except OSError as error:
        return f"cannot write there ({error.strerror or error})"
    if not existed:
        path.unlink()
    return None


def _prepare_out(out: str, config_text: str) -> Path:
    """Create ``--out`` and write ``config.yaml`` in it, before the run."""
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"--out {out!r} is a file, not a directory")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "config.yaml").write_text(config_text)
    except OSError as error:
        raise ConfigError(f"--out {out!r}: cannot write there ({error.strerror or error})") from None
    return out_dir


def _cmd_run(args: argparse.Namespace) -> int:
    from layered_locomotion.config import dump_config
    from layered_locomotion.output import write_run
    from layered_locomotion.scheduler import build_stack

    config = _load_checked(args)
    if args.video:
        if "video_path" not in type(config.sim).model_fields:
            raise ConfigError(f"sim kind {config.sim.kind!r} does not record video", path="sim.kind")
        reason = _unwritable_reason(Path(args.video))
        if reason is None:
            config = _load_checked(args, (f"sim.video_path={json.dumps(args.video)}",))
        else:
            print(f"warning: --video {args.video!r}: {reason}; running without video", file=sys.stderr)
    out_dir = _prepare_out(args.out, dump_config(config)) if args.out else None
    stack = build_stack(config)
    result = stack.run(progress=None if args.quiet else _progress_bar)
    summary = result.summary()
    summary["config"] = args.config
    if out_dir is not None:
        try:
            from layered_locomotion.robots.limbs import robot_joint_groups

            write_run(out_dir, result, summary, plots=not args.no_plots, mass=config.robot.mass,
                      title=f"{Path(args.config).name} — {config.mpc.kind}",
                      joint_groups=robot_joint_groups(config.robot))
        except OSError as error:
            print(json.dumps(summary, indent=2))
            raise LayeredLocomotionError(f"--out {args.out!r}: writing the results failed ({error})") from None
    print(json.dumps(summary, indent=2))
    return 0 if result.success else 1


TABLE1_ONLY = ("trials", "payloads", "terrains", "seed", "duration", "base_config", "set", "executor",
               "scheduler_address", "quiet", "no_plots", "allow_dirty")


def _cmd_table1(args: argparse.Namespace) -> int:
    import signal

    from layered_locomotion.experiments import table1

    def _split(text: str | None, default: tuple) -> tuple:
        return tuple(part.strip() for part in text.split(",") if part.strip()) if text else default

    try:
        payloads = tuple(float(p) for p in _split(args.payloads, table1.PAYLOADS_KG))
    except ValueError:
        raise ConfigError(f"--payloads must be comma-separated numbers [kg], got {args.payloads!r}") from None

    def _terminate(signum: int, frame: object) -> None:  # kill PID: stop like Ctrl-C (workers cleaned up)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        cells = table1.run_table1(
            Path(args.out),
            trials=args.trials if args.trials is not None else table1.DEFAULT_TRIALS,
            payloads=payloads,
            terrains=_split(args.terrains, table1.TERRAINS),
            variants=_split(args.variants, table1.VARIANTS),
            seed=args.seed if args.seed is not None else table1.DEFAULT_SEED,
            duration_s=args.duration if args.duration is not None else table1.DEFAULT_DURATION_S,
            base_config=args.base_config,
            overrides=tuple(args.set or ()),
            variant_overrides={"nominal": tuple(args.set_nominal), "stable": tuple(args.set_stable)},
            workers=args.workers,
            executor=args.executor or "local",
            scheduler_address=args.scheduler_address,
            quiet=bool(args.quiet),
            plots=not args.no_plots,
            allow_dirty=bool(args.allow_dirty),
        )
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished trials are in {Path(args.out) / 'trials.jsonl'}; "
              "rerun the same command to resume", file=sys.stderr)
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(f"results written to {args.out}/ ({sum(c['trials'] for c in cells)} trials)", file=sys.stderr)
    return 0


HUMANOID_OPTIONS = ("robot", "scenarios", "video")
HUMANOID_SHARED = ("set", "quiet", "no_plots", "allow_dirty")  # table1's, which the humanoid experiment takes too


def _cmd_humanoid(args: argparse.Namespace) -> int:
    from layered_locomotion.experiments.humanoid import SCENARIOS, VARIANTS, run_humanoid

    given = [name for name in TABLE1_ONLY if name not in HUMANOID_SHARED and getattr(args, name) not in (None, False, [])]
    if given or args.cases:
        flags = ", ".join("--" + name.replace("_", "-") for name in [*given, *(["cases"] if args.cases else [])])
        raise LayeredLocomotionError(f"{flags}: not an option of `experiment humanoid`")

    def _split(text: str | None, default: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(part.strip() for part in text.split(",") if part.strip()) if text else default

    out_dir = Path(args.out)
    run_humanoid(
        out_dir,
        robot=args.robot or "ergocub",
        variants=_split(args.variants, VARIANTS),
        scenarios=_split(args.scenarios, tuple(SCENARIOS)),
        overrides={variant: (*(args.set or ()), *given) for variant, given in
                   (("nominal", args.set_nominal), ("stable", args.set_stable))},
        workers=args.workers,
        plots=not args.no_plots,
        video=bool(args.video),
        quiet=bool(args.quiet),
        allow_dirty=bool(args.allow_dirty),
    )
    print(f"results written to {out_dir}/", file=sys.stderr)
    return 0


def _cmd_experiment(args: argparse.Namespace) -> int:
    if args.name == "table1":
        given = [name for name in HUMANOID_OPTIONS if getattr(args, name) not in (None, False, [])]
        if given:
            raise LayeredLocomotionError(
                f"{', '.join('--' + name for name in given)}: only for `experiment humanoid`")
        return _cmd_table1(args)
    if args.name == "humanoid":
        return _cmd_humanoid(args)
    given = [name for name in (*TABLE1_ONLY, *HUMANOID_OPTIONS) if getattr(args, name) not in (None, False, [])]
    if given:
        flags = ", ".join("--" + name.replace("_", "-") for name in given)
        raise LayeredLocomotionError(f"{flags}: only for `experiment table1` or `experiment humanoid`")
    out_dir = Path(args.out)
    overrides = {"nominal": tuple(args.set_nominal), "stable": tuple(args.set_stable)}
    if args.name == "fig1":
        from layered_locomotion.experiments.fig1 import CASES, run_fig1

        cases = tuple(args.cases.split(",")) if args.cases else tuple(CASES)
        unknown = set(cases) - set(CASES)
        if unknown:
            raise LayeredLocomotionError(f"unknown fig1 cases {sorted(unknown)}; cases are {sorted(CASES)}")
        variants = tuple((args.variants or "nominal,stable").split(","))
        run_fig1(out_dir, cases=cases, variants=variants, overrides=overrides, workers=args.workers)
    else:
        from layered_locomotion.experiments.adaptation import VARIANTS, run_adaptation

        variants = tuple(args.variants.split(",")) if args.variants else tuple(VARIANTS)
        run_adaptation(out_dir, variants=variants, overrides=overrides, workers=args.workers)
    print(f"results written to {out_dir}/", file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="layered-locomotion", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)

    run = commands.add_parser("run", help="run a stack config")
    run.add_argument("config", help="stack YAML file (paths are relative to the working directory)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a dotted key (YAML value)")
    run.add_argument("--out", help="directory for summary.json, the time series and plots")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.add_argument("--video", metavar="PATH.mp4", help="offscreen video (MuJoCo; skipped with a warning without GL)")
    run.set_defaults(handler=_cmd_run)

    validate = commands.add_parser("validate", help="check a stack config without running it")
    validate.add_argument("config", help="stack YAML file (paths are relative to the working directory)")
    validate.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    validate.set_defaults(handler=_cmd_validate)

    plugins = commands.add_parser("plugins", help="list the installed plugin kinds per group (layers, terrain, robot_source)")
    plugins.add_argument("--json", action="store_true")
    plugins.set_defaults(handler=_cmd_plugins)

    experiment = commands.add_parser("experiment", help="run one of the paper's experiments")
    experiment.add_argument("name", choices=["fig1", "adaptation", "table1", "humanoid"])
    experiment.add_argument("--out", required=True, help="output directory")
    experiment.add_argument("--variants", default=None,
                            help="comma-separated variants (default: fig1, table1 and humanoid nominal,stable; "
                                 "adaptation nominal,stable,stable_predict_estimate)")
    experiment.add_argument("--cases", default=None, help="fig1 cases, e.g. a,b,c")
    experiment.add_argument("--workers", type=int, default=2, help="worker processes")
    experiment.add_argument("--set-nominal", action="append", default=[], metavar="KEY=VALUE",
                            help="override a key of the nominal variant's stack, e.g. mpc.weights.force=5")
    experiment.add_argument("--set-stable", action="append", default=[], metavar="KEY=VALUE",
                            help="override a key of the stable variant's stack, e.g. mpc.k2=[1,1,1]")
    table1 = experiment.add_argument_group("table1 (randomised trial campaign, resumable)")
    table1.add_argument("--trials", type=int, default=None, help="trials per cell (default 50)")
    table1.add_argument("--payloads", default=None, help="payloads [kg], e.g. 0,10,15 (the default)")
    table1.add_argument("--terrains", default=None, help="flat,stairs (the default)")
    table1.add_argument("--seed", type=int, default=None, help="campaign seed (default 0)")
    table1.add_argument("--duration", type=float, default=None, metavar="SECONDS",
                        help="simulated seconds per flat trial, the least per stairs trial, which lasts until "
                             "its command has crossed the pyramid (default 10)")
    table1.add_argument("--base-config", default=None, metavar="PATH",
                        help="stack YAML (default configs/aliengo_table1.yaml, else configs/aliengo_trot_flat.yaml, "
                             "looked up in the working directory, then in the source checkout)")
    table1.add_argument("--set", action="append", default=None, metavar="KEY=VALUE",
                        help="override a key of every trial's (table1) or case's (humanoid) stack")
    table1.add_argument("--executor", choices=["local", "dask"], default=None,
                        help="local worker processes (default) or dask.distributed (needs the [dask] extra)")
    table1.add_argument("--scheduler-address", default=None, metavar="tcp://HOST:PORT",
                        help="Dask scheduler; without it --executor dask starts a LocalCluster of --workers")
    table1.add_argument("--quiet", action="store_true", help="no progress bar, no table (table1 and humanoid)")
    table1.add_argument("--no-plots", action="store_true", help="skip the PNG plots (table1 and humanoid)")
    table1.add_argument("--allow-dirty", action="store_true",
                        help="run from a checkout with uncommitted changes (recorded in campaign.json, or "
                             "humanoid's results.json; table1 and humanoid)")
    humanoid = experiment.add_argument_group("humanoid (walking with a box, a growing payload, pushes; §IV-B)")
    humanoid.add_argument("--robot", default=None, help="ergocub (the default, the paper's) or g1")
    humanoid.add_argument("--scenarios", default=None,
                          help="comma-separated: box_speeds,growing_payload,pushes (the default: all)")
    humanoid.add_argument("--video", action="store_true",
                          help="an MP4 per case when offscreen GL works (MUJOCO_GL=egl or osmesa); skipped otherwise")
    experiment.set_defaults(handler=_cmd_experiment)
    return parser


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    warnings.formatwarning = _one_line_warning  # a CLI's warnings are for its user, not a traceback
    try:
        return args.handler(args)
    except LayeredLocomotionError as error:
        # One line, whatever the input held (a key or value with a line break).
        print("error: " + str(error).replace("\r", "\\r").replace("\n", "\\n"), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception:  # unexpected: keep the traceback, but exit cleanly
        traceback.print_exc()
        return 3


if __name__ == "__main__":
    sys.exit(main())
