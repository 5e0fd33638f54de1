"""Resumable trial campaigns: a manifest, an append-only JSON-lines store, and
the loop that submits unfinished trials to an executor and records each one
as soon as it finishes.

Files in the campaign directory:

* ``campaign.json`` — the manifest: what every trial depends on besides its own
  spec (base config, duration, seed, overrides, ...). A rerun with a different
  manifest is refused, so one ``trials.jsonl`` never mixes two setups.
* ``trials.jsonl`` — one JSON object per finished trial, appended by the
  parent process, flushed and fsync'ed before the next one is taken: a crash or
  Ctrl-C loses at most the trials still running. A torn last line (the process
  died while writing it) is dropped on the next load.
* ``.lock`` — held (``flock``) while a campaign runs, so two runs never append
  to the same store.
"""

from __future__ import annotations

import json
import math
import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Hashable, Iterator, Mapping, Sequence

from layered_locomotion.exceptions import ConfigError, LayeredLocomotionError
from layered_locomotion.experiments.executors import Completion, TrialExecutor

MANIFEST = "campaign.json"
TRIALS = "trials.jsonl"
LOCK = ".lock"

Record = dict[str, Any]


class CampaignError(LayeredLocomotionError):
    """A campaign directory cannot be used as asked (mismatched manifest, corrupt store, busy)."""


def _canonical(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples become lists, ...)."""
    return json.loads(json.dumps(value))


def check_manifest(directory: Path, manifest: Mapping[str, Any], *, ignore: Sequence[str] = ()) -> None:
    """Write ``DIR/campaign.json`` if the directory is new; otherwise refuse
    (:class:`ConfigError`) if the stored manifest differs from ``manifest`` in
    any key but those in ``ignore`` (informative entries, e.g. a file path).

    A ``trials.jsonl`` without a manifest is refused too (unknown provenance).
    """
    directory.mkdir(parents=True, exist_ok=True)
    path, trials = directory / MANIFEST, directory / TRIALS
    wanted = _canonical(dict(manifest))
    if not path.exists():
        if trials.exists() and trials.stat().st_size > 0:
            raise ConfigError(
                f"{trials} exists but {path} does not: cannot tell how its trials were made; "
                "use a new --out directory"
            )
        _atomic_write(path, json.dumps(wanted, indent=2) + "\n")
        return
    try:
        stored = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ConfigError(f"{path} is not valid JSON ({error}); use a new --out directory") from None
    keys = sorted((set(stored) | set(wanted)) - set(ignore))
    differing = [key for key in keys if stored.get(key) != wanted.get(key)]
    if differing:
        lines = "\n".join(
            f"  {key}: stored {_short(stored.get(key))}, now {_short(wanted.get(key))}" for key in differing
        )
        raise ConfigError(
            f"{directory} holds a campaign made with different settings:\n{lines}\n"
            "rerun with the original settings to resume it, or choose another --out directory",
            path="out",
        )


def json_safe(value: Any) -> Any:
    """``value`` with non-finite floats as ``None``, tuples and numpy values as
    plain lists and numbers (strict JSON)."""
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        return json_safe(value.tolist())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def _short(value: Any, limit: int = 80) -> str:
    text = json.dumps(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _atomic_write(path: Path, text: str) -> None:
    temporary = path.with_suffix(path.suffix + ".tmp")
    with open(temporary, "w") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


@contextmanager
def campaign_lock(directory: Path) -> Iterator[None]:
    """Hold ``DIR/.lock`` exclusively (raises :class:`CampaignError` if another
    run holds it). A no-op where ``fcntl`` is unavailable."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / LOCK, "w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise CampaignError(f"another campaign run is using {directory} (it holds {directory / LOCK})") from None
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


class TrialStore:
    """The append-only ``trials.jsonl`` of a campaign.

    Args:
        path: the JSON-lines file.
        key: a record's key (the trial spec it belongs to).
    """

    def __init__(self, path: Path, key: Callable[[Mapping[str, Any]], Hashable]) -> None:
        self.path = Path(path)
        self.key = key

    def load(self) -> dict[Hashable, Record]:
        """Records by key (a later record of the same key wins). A torn last
        line is cut off the file; any other unreadable line is an error."""
        if not self.path.exists():
            return {}
        data = self.path.read_bytes()
        body, newline, tail = data.rpartition(b"\n")
        records: dict[Hashable, Record] = {}
        for number, line in enumerate(body.split(b"\n") if newline else [], start=1):
            if not line.strip():
                continue
            record = self._parse(line)
            if record is None:
                raise CampaignError(f"{self.path}:{number} is not a trial record; fix or remove that line")
            records[self.key(record)] = record
        if tail.strip():  # the last line has no newline: its write may have been cut
            record = self._parse(tail)
            if record is None:
                self._truncate(len(body) + len(newline), tail)
            else:
                with open(self.path, "ab") as handle:
                    handle.write(b"\n")
                records[self.key(record)] = record
        return records

    @staticmethod
    def _parse(line: bytes) -> Record | None:
        try:
            record = json.loads(line)
        except ValueError:
            return None
        return record if isinstance(record, dict) else None

    def _truncate(self, offset: int, line: bytes) -> None:
        print(f"warning: dropping an incomplete last line of {self.path} ({len(line)} bytes)", file=sys.stderr)
        with open(self.path, "r+b") as handle:
            handle.truncate(offset)
            os.fsync(handle.fileno())

    def append(self, record: Mapping[str, Any]) -> None:
        """Append one record as one line, flushed and fsync'ed."""
        line = json.dumps(json_safe(record), allow_nan=False, separators=(",", ":")) + "\n"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "a") as handle:
            handle.write(line)
            handle.flush()
            os.fsync(handle.fileno())


@dataclass(frozen=True)
class CampaignProgress:
    """What a progress callback is told after each recorded trial.

    Attributes:
        record: the record just written.
        done: trials of this campaign's grid finished so far (resumed ones included).
        total: trials in the grid.
    """

    record: Record
    done: int
    total: int


def run_campaign(
    jobs: Sequence[Any],
    *,
    key: Callable[[Any], Hashable],
    function: Callable[[Any], Record],
    failure: Callable[[Any, str], Record],
    store: TrialStore,
    executor: TrialExecutor,
    on_start: Callable[[Sequence[Record], int], None] | None = None,
    on_record: Callable[[CampaignProgress], None] | None = None,
) -> list[Record]:
    """Run every job whose key is not in ``store`` and record each as it finishes.

    Args:
        jobs: the campaign's grid (picklable for process/Dask executors).
        key: a job's key; must equal ``store.key`` of its record.
        function: job -> record (runs in the executor).
        failure: (job, error text) -> the record of a job that raised.
        store: where records go.
        executor: where jobs run; closed (cancelling what is pending) on return or error.
        on_start: called with the already finished records and the number to run.
        on_record: called after each record is written.

    Returns:
        The records of all ``jobs``, in ``jobs`` order.
    """
    finished = store.load()
    by_key = {key(job): job for job in jobs}
    if len(by_key) != len(jobs):
        raise ConfigError("campaign jobs have duplicate keys")
    done = {k: finished[k] for k in by_key if k in finished}
    pending = [job for job in jobs if key(job) not in done]
    if on_start is not None:
        on_start(list(done.values()), len(pending))
    cancel = True
    try:
        for job in pending:
            executor.submit(key(job), function, job)
        for completion in executor.completions():
            record = _record_of(completion, by_key, failure)
            store.append(record)
            done[completion.key] = record
            if on_record is not None:
                on_record(CampaignProgress(record, len(done), len(jobs)))
        cancel = False
    finally:
        executor.close(cancel=cancel)
    return [done[key(job)] for job in jobs if key(job) in done]


def _record_of(completion: Completion, by_key: Mapping[Hashable, Any], failure: Callable[[Any, str], Record]) -> Record:
    job = by_key[completion.key]
    if completion.error is not None:
        return failure(job, completion.error)
    if not isinstance(completion.value, dict):
        return failure(job, f"TypeError: trial returned {type(completion.value).__name__}, not a record dict")
    return completion.value
