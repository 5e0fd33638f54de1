"""Helpers shared by the experiments: running a config, progress, result files."""

from __future__ import annotations

import csv
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from layered_locomotion.config.stack import apply_overrides, config_from_dict
from layered_locomotion.scheduler import RunResult, build_stack
from layered_locomotion.scheduler.loop import ProgressCallback


def run_config_dict(
    data: Mapping[str, Any], *, overrides: Sequence[str] = (), progress: ProgressCallback | None = None
) -> RunResult:
    """Validate, build and run a stack given as a mapping; ``progress`` is the
    run's (:meth:`~layered_locomotion.scheduler.Stack.run`)."""
    config = config_from_dict(apply_overrides(_deep_copy(data), overrides))
    return build_stack(config).run(progress=progress)


class CaseProgress:
    """A run's progress as one line per ``step_percent`` on stderr, named after
    the case: several worker processes share the stream, so no bar redrawn in
    place. Use as the run's ``progress(ticks_done, ticks_total)``."""

    def __init__(self, label: str, case: object, *, step_percent: int = 10) -> None:
        self.prefix = f"[{label}] {case}"
        self.step_percent = step_percent
        self._reported = 0  # percent already printed

    def __call__(self, done: int, total: int) -> None:
        percent = 100 * done // total
        if percent >= self._reported + self.step_percent:
            self._reported = percent - percent % self.step_percent
            print(f"{self.prefix}: {self._reported:3d} %", file=sys.stderr, flush=True)


def _deep_copy(data: Any) -> Any:
    if isinstance(data, Mapping):
        return {k: _deep_copy(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_deep_copy(v) for v in data]
    return data


def run_parallel(
    function: Callable[[Any], Any], jobs: Sequence[Any], *, workers: int, label: str
) -> list[Any]:
    """Run ``function`` on each job (in worker processes when ``workers > 1``),
    printing one progress line per finished job; results keep the job order."""
    results: list[Any] = [None] * len(jobs)
    if workers <= 1:
        for index, job in enumerate(jobs):
            results[index] = function(job)
            _progress(label, index + 1, len(jobs), job)
        return results
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(function, job): index for index, job in enumerate(jobs)}
        done = 0
        from concurrent.futures import as_completed

        for future in as_completed(futures):
            index = futures[future]
            results[index] = future.result()
            done += 1
            _progress(label, done, len(jobs), jobs[index])
    return results


def _progress(label: str, done: int, total: int, job: Any) -> None:
    print(f"[{label}] {done}/{total} done: {job}", file=sys.stderr, flush=True)


def write_table(out_dir: Path, name: str, rows: list[dict[str, Any]], *, key: str) -> None:
    """``DIR/name.json`` as ``{key: rows}`` and ``DIR/name.csv`` (lists flattened)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{name}.json").write_text(json.dumps({key: rows}, indent=2))
    if not rows:
        return
    with open(out_dir / f"{name}.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: json.dumps(v) if isinstance(v, (list, dict)) else v for k, v in row.items()})


def format_table(rows: Iterable[Mapping[str, Any]], columns: Sequence[str]) -> str:
    """A fixed-width text table of ``columns``."""
    def cell(value: Any) -> str:
        if isinstance(value, float):
            return f"{value:.4g}"
        if isinstance(value, list):
            return "[" + ", ".join(f"{v:.3f}" if isinstance(v, float) else str(v) for v in value) + "]"
        return str(value)

    table = [[cell(row.get(c)) for c in columns] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in table)) if table else len(c) for i, c in enumerate(columns)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(columns, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines.extend("  ".join(v.ljust(w) for v, w in zip(r, widths)) for r in table)
    return "\n".join(lines)
