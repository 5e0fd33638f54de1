"""Where campaign trials run: a small executor interface and three executors.

An executor takes jobs (``submit(key, function, argument)``) and yields one
:class:`Completion` per job as jobs finish (``completions()``), in completion
order. An exception raised by a job's function is caught *in the executor* and
reported as the completion's ``error`` text (type, message, traceback): a
failing job never stops the others. ``KeyboardInterrupt`` and other
``BaseException``\\ s are not caught. ``close(cancel=True)`` drops pending jobs
and stops the workers (used on Ctrl-C).

* :class:`InProcessExecutor` runs each job in the calling process, lazily, when
  ``completions()`` is iterated (``--workers 1``).
* :class:`LocalProcessExecutor` runs jobs in worker processes
  (:class:`concurrent.futures.ProcessPoolExecutor`); workers run in their own
  process group and ignore SIGINT, so Ctrl-C reaches the parent only, which
  then terminates them. If the parent is killed outright (SIGKILL), a worker
  exits once its current job ends.
* :class:`DaskExecutor` submits to a ``dask.distributed`` scheduler (an address,
  or a ``LocalCluster`` it starts itself). Needs the ``[dask]`` extra.

Another backend (Ray, a batch queue, ...) only has to implement
:class:`TrialExecutor`; :func:`make_executor` maps the CLI's ``--executor``
names to the built-in ones.
"""

from __future__ import annotations

import os
import signal
import traceback
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, Hashable, Iterator, NamedTuple, Protocol, runtime_checkable

from layered_locomotion.exceptions import ConfigError, LayeredLocomotionError

EXECUTORS = ("local", "dask")


class ExecutorError(LayeredLocomotionError, RuntimeError):
    """The executor itself failed (a worker process died, the scheduler is
    unreachable): not a failure of one job."""


class Completion(NamedTuple):
    """One finished job.

    Attributes:
        key: the key it was submitted with.
        value: the function's return value (``None`` if it raised).
        error: ``"Type: message"`` and the traceback if the function raised, else ``None``.
    """

    key: Hashable
    value: Any
    error: str | None


@runtime_checkable
class TrialExecutor(Protocol):
    """Submit jobs, then iterate their completions (see the module docstring)."""

    def submit(self, key: Hashable, function: Callable[[Any], Any], argument: Any) -> None: ...

    def completions(self) -> Iterator[Completion]: ...

    def close(self, *, cancel: bool = False) -> None: ...

    def __enter__(self) -> "TrialExecutor": ...

    def __exit__(self, *exc_info: Any) -> None: ...


def error_text(error: BaseException) -> str:
    """``"Type: message"`` followed by the formatted traceback (remote parts included)."""
    trace = "".join(traceback.format_exception(error)).rstrip()
    return f"{type(error).__name__}: {error}\n{trace}"


class _Base:
    def __enter__(self) -> "_Base":
        return self

    def __exit__(self, exc_type: Any, *_: Any) -> None:
        self.close(cancel=exc_type is not None)

    def close(self, *, cancel: bool = False) -> None:  # pragma: no cover - overridden
        raise NotImplementedError


class InProcessExecutor(_Base):
    """Runs each job in this process when its completion is requested (in submit order)."""

    def __init__(self) -> None:
        self._pending: list[tuple[Hashable, Callable[[Any], Any], Any]] = []

    def submit(self, key: Hashable, function: Callable[[Any], Any], argument: Any) -> None:
        self._pending.append((key, function, argument))

    def completions(self) -> Iterator[Completion]:
        while self._pending:
            key, function, argument = self._pending.pop(0)
            try:
                value = function(argument)
            except Exception as error:  # a failing job is a result, not a crash
                yield Completion(key, None, error_text(error))
            else:
                yield Completion(key, value, None)

    def close(self, *, cancel: bool = False) -> None:
        self._pending.clear()


def _worker_init() -> None:
    """Detach a worker from Ctrl-C: its own process group (a terminal's SIGINT
    reaches the parent only; CasADi would otherwise catch it mid-solve), SIGINT
    ignored, SIGTERM back to its default (the parent may have a handler)."""
    if hasattr(os, "setpgrp"):
        os.setpgrp()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


class LocalProcessExecutor(_Base):
    """Jobs in ``workers`` local worker processes.

    Args:
        workers: number of processes (at least 1).

    A worker that dies (segfault, out of memory) breaks the pool: the
    remaining completions raise :class:`ExecutorError` instead of being
    reported as job failures, since it is unknown which job killed it.
    """

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ConfigError(f"need at least one worker, got {workers}", path="workers")
        self.workers = workers
        self._pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init)
        self._futures: dict[Future, Hashable] = {}

    def submit(self, key: Hashable, function: Callable[[Any], Any], argument: Any) -> None:
        self._futures[self._pool.submit(function, argument)] = key

    def completions(self) -> Iterator[Completion]:
        while self._futures:
            done, _ = wait(list(self._futures), return_when=FIRST_COMPLETED)
            for future in done:
                key = self._futures.pop(future)
                try:
                    value = future.result()
                except BrokenProcessPool as error:
                    raise ExecutorError(
                        f"a worker process died ({error}); jobs still pending were not run (rerun to resume)"
                    ) from None
                except Exception as error:
                    yield Completion(key, None, error_text(error))
                else:
                    yield Completion(key, value, None)

    def close(self, *, cancel: bool = False) -> None:
        if not cancel:
            self._pool.shutdown(wait=True)
            return
        self._futures.clear()
        # No public API before Python 3.14 (terminate_workers): the pool's process table.
        processes = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:  # running jobs would otherwise finish first
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(timeout=5)


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise ConfigError(
            "the Dask executor needs dask.distributed: pip install 'layered-locomotion[dask]' "
            "(or pip install 'dask[distributed]')",
            path="executor",
        ) from None
    return distributed


class DaskExecutor(_Base):
    """Jobs on a ``dask.distributed`` cluster.

    Args:
        address: scheduler address (``tcp://host:8786``); ``None`` starts a
            ``LocalCluster`` with ``workers`` single-threaded worker processes.
        workers: workers of the local cluster (ignored with ``address``).
        processes: local cluster workers are processes (``False``: threads in
            this process, for tests).

    Each job is submitted with ``pure=False`` (always run, never deduplicated);
    dask retries a job whose worker died and reports ``KilledWorker`` after its
    ``allowed-failures`` limit, which becomes the job's error.
    """

    def __init__(self, address: str | None = None, *, workers: int = 2, processes: bool = True) -> None:
        distributed = _import_distributed()
        self._distributed = distributed
        self._cluster = None
        try:
            if address is None:
                self._cluster = distributed.LocalCluster(
                    n_workers=max(1, workers), threads_per_worker=1, processes=processes,
                    dashboard_address=":0",  # any free port: never clash with another cluster
                )
                self._client = distributed.Client(self._cluster)
            else:
                self._client = distributed.Client(address, timeout="20s")
        except OSError as error:
            if self._cluster is not None:
                self._cluster.close()
            raise ExecutorError(f"cannot reach the Dask scheduler {address!r}: {error}") from None
        self._futures: dict[Any, Hashable] = {}

    @property
    def client(self) -> Any:
        """The ``distributed.Client`` in use."""
        return self._client

    def submit(self, key: Hashable, function: Callable[[Any], Any], argument: Any) -> None:
        future = self._client.submit(function, argument, pure=False)
        self._futures[future] = key

    def completions(self) -> Iterator[Completion]:
        if not self._futures:
            return
        for future in self._distributed.as_completed(list(self._futures)):
            key = self._futures.pop(future)
            try:
                value = future.result()
            except Exception as error:
                yield Completion(key, None, error_text(error))
            else:
                yield Completion(key, value, None)
            future.release()

    def close(self, *, cancel: bool = False) -> None:
        if cancel and self._futures:
            self._client.cancel(list(self._futures))
        self._futures.clear()
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(
    kind: str, *, workers: int, scheduler_address: str | None = None
) -> TrialExecutor:
    """The executor named ``kind`` (``local`` or ``dask``).

    ``local`` with ``workers == 1`` runs in-process; ``dask`` without an
    address starts a ``LocalCluster`` of ``workers`` processes.
    """
    if kind == "local":
        if scheduler_address is not None:
            raise ConfigError("--scheduler-address needs --executor dask", path="scheduler_address")
        return InProcessExecutor() if workers <= 1 else LocalProcessExecutor(workers)
    if kind == "dask":
        return DaskExecutor(scheduler_address, workers=workers)
    raise ConfigError(f"unknown executor {kind!r}; choose one of {', '.join(EXECUTORS)}", path="executor")
