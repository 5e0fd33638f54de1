"""Running (or resuming) a Table I campaign: the trials through an executor into
``trials.jsonl``, then ``results.json``, the plots and the table."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from layered_locomotion.config.stack import read_yaml
from layered_locomotion.experiments.campaign import (
    TRIALS,
    TrialStore,
    campaign_lock,
    check_manifest,
    json_safe,
    run_campaign,
)
from layered_locomotion.experiments.executors import TrialExecutor, make_executor
from layered_locomotion.experiments.provenance import provenance
from layered_locomotion.experiments.table1.grid import (
    DEFAULT_SEED,
    DEFAULT_TRIALS,
    PAYLOADS_KG,
    TERRAINS,
    VARIANTS,
    make_specs,
    record_key,
)
from layered_locomotion.experiments.table1.metrics import aggregate
from layered_locomotion.experiments.table1.progress import TrialProgress
from layered_locomotion.experiments.table1.report import format_table1, plot_table1
from layered_locomotion.experiments.table1.settings import (
    DEFAULT_DURATION_S,
    MANIFEST_INFO_KEYS,
    CampaignSettings,
    TrialJob,
    check_settings,
    default_base_config,
    merged_variant_overrides,
)
from layered_locomotion.experiments.table1.trial import failure_record, run_trial


def run_table1(
    out_dir: Path,
    *,
    trials: int = DEFAULT_TRIALS,
    payloads: Sequence[float] = PAYLOADS_KG,
    terrains: Sequence[str] = TERRAINS,
    variants: Sequence[str] = VARIANTS,
    seed: int = DEFAULT_SEED,
    duration_s: float = DEFAULT_DURATION_S,
    base_config: str | Path | None = None,
    overrides: Sequence[str] = (),
    variant_overrides: Mapping[str, Sequence[str]] | None = None,
    workers: int = 2,
    executor: str | TrialExecutor = "local",
    scheduler_address: str | None = None,
    quiet: bool = False,
    plots: bool = True,
    trial_function: Callable[[TrialJob], dict[str, Any]] = run_trial,
    allow_dirty: bool = False,
    source: Path | None = None,
) -> list[dict[str, Any]]:
    """Run (or resume) the Table I campaign in ``out_dir`` and return ``results.json``'s cells.

    Writes ``campaign.json`` (first run), appends to ``trials.jsonl`` as trials
    finish, then writes ``results.json`` and the plots and prints the table.

    Args:
        trials: trials per cell. payloads: [kg]. terrains: of :data:`TERRAINS`.
        variants: MPC kinds. seed: campaign seed. duration_s: per trial [s].
        base_config: stack YAML (default :func:`default_base_config`).
        overrides: ``dotted.key=value`` applied to every trial.
        variant_overrides: variant -> overrides for that variant's trials only.
        workers: parallel trials (``local``: processes, 1 = in-process; ``dask``: local cluster size).
        executor: ``"local"``, ``"dask"``, or a :class:`TrialExecutor` instance.
        scheduler_address: Dask scheduler (``tcp://host:8786``); none starts a LocalCluster.
        quiet: no progress bar and no table print.
        trial_function: job -> record (injectable for tests; must be picklable
            for process/Dask executors).
        allow_dirty: run from a checkout with uncommitted changes (recorded in
            ``campaign.json``'s ``provenance``; refused otherwise).
        source: the code's checkout (default: the one the package runs from).

    ``campaign.json`` records the ``provenance`` (commit, dirty, versions);
    resuming with another commit or other versions is refused.
    """
    out_dir = Path(out_dir)
    path = Path(base_config) if base_config is not None else default_base_config()
    data = read_yaml(path)
    settings = CampaignSettings(
        base_config=data, base_config_path=str(path), duration_s=float(duration_s), seed=int(seed),
        overrides=tuple(overrides),
        variant_overrides=merged_variant_overrides(variant_overrides),
    )
    check_settings(settings, variants)
    specs = make_specs(trials=trials, payloads=payloads, terrains=terrains, variants=variants, seed=seed)
    settings = dataclasses.replace(settings, provenance=provenance(source, allow_dirty=allow_dirty))
    jobs = [TrialJob(spec, settings) for spec in specs]
    progress = TrialProgress(len(jobs), variants, quiet=quiet)
    with campaign_lock(out_dir):
        check_manifest(out_dir, settings.manifest(), ignore=MANIFEST_INFO_KEYS)
        runner = (
            make_executor(executor, workers=workers, scheduler_address=scheduler_address)
            if isinstance(executor, str) else executor
        )
        try:
            records = run_campaign(
                jobs,
                key=lambda job: job.spec.key,
                function=trial_function,
                failure=failure_record,
                store=TrialStore(out_dir / TRIALS, record_key),
                executor=runner,
                on_start=progress.start,
                on_record=progress.update,
            )
        finally:
            progress.close()
    cells = aggregate(records, payloads=payloads, terrains=terrains, variants=variants)
    (out_dir / "results.json").write_text(json.dumps(json_safe(cells), indent=2) + "\n")
    if plots:
        plot_table1(out_dir, cells, variants=variants)
    if not quiet:
        print(format_table1(cells, variants=variants))
    return cells
