"""A layer stepped in a worker process (``schedule.parallel``).

The worker builds its own copy of the layer from the stack's config, with the
random generator in the state :func:`~layered_locomotion.scheduler.build_stack`
gave the serial layer, so both copies start identical. The loop sends it the
inputs of tick k and collects the output when it is due (tick k + delay); the
worker steps the requests in the order they were sent, so it sees exactly the
sequence of calls the serial layer would have seen.

The ``spawn`` start method is used: CasADi, MuJoCo and BLAS thread pools are
not safe to fork.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time as wall
import traceback
from collections import deque
from itertools import zip_longest
from multiprocessing.connection import Connection
from typing import Any, NamedTuple

import numpy as np

from layered_locomotion.config.stack import StackConfig
from layered_locomotion.exceptions import LayeredLocomotionError, SolverError, WorkerError

POLL_S = 0.2
"""How often a waiting loop checks that the worker is still alive [s]."""

SAME = "layered_locomotion.worker:same-as-last"
"""Sent in place of an input that is the object sent in the previous request."""

SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""The worker's environment: it is to use one core, and thread pools of its own
would compete with the loop's core (OpenBLAS's idle threads spin)."""

START_TIMEOUT_S = 300.0
"""Longest wait for the worker to import and build its layer [s]."""


def failure_report(failure: BaseException) -> str:
    """The run's ``error`` text for ``failure``, as the serial loop words it."""
    if isinstance(failure, LayeredLocomotionError):
        return f"{type(failure).__name__}: {failure}"
    where = traceback.extract_tb(failure.__traceback__)[-1]
    return f"unexpected {type(failure).__name__} at {where.filename}:{where.lineno}: {failure}"


def _serve(
    connection: Connection, config: StackConfig, layer: str, rng_state: dict[str, Any], core: int | None
) -> None:
    # Ctrl-C reaches the whole process group: the parent shuts the worker down.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if core is not None:
        os.sched_setaffinity(0, {core})
    from layered_locomotion.scheduler.loop import build_layer

    try:
        rng = np.random.Generator(getattr(np.random, rng_state["bit_generator"])())
        rng.bit_generator.state = rng_state
        built = build_layer(config, layer, rng=rng)
    except BaseException as failure:  # reported to the parent, which stops the run
        connection.send(("error", failure_report(failure)))
        return
    connection.send(("ready",))
    inputs: tuple[Any, ...] = ()  # of the last step
    while True:
        try:
            message = connection.recv()
        except EOFError:  # the parent is gone
            return
        verb = message[0]
        if verb == "stop":
            return
        began = wall.perf_counter()
        try:
            if verb == "reset":
                built.reset(initial_state=message[1])
                connection.send(("done",))
            else:  # "step": (verb, inputs, tick, time)
                inputs = tuple(
                    last if isinstance(given, str) and given == SAME else given
                    for last, given in zip_longest(inputs, message[1])
                )
                output = built.step(*inputs, tick=message[2], time=message[3])
                duration = wall.perf_counter() - began
                connection.send(("output", output, built.fallback_count, duration))
        except SolverError as error:
            # Not the exception itself: its keyword-only constructor does not unpickle.
            connection.send(("solver_error", str(error), error.problem, error.status, wall.perf_counter() - began))
        except Exception as failure:
            connection.send(("error", failure_report(failure)))


class WorkerOutput(NamedTuple):
    """What one step in the worker gave.

    Attributes:
        value: the layer's output (None when it raised a :class:`SolverError`).
        solver_error: the :class:`SolverError` the layer raised, if it did.
        duration_s: wall-clock duration of the step in the worker [s].
    """

    value: Any
    solver_error: SolverError | None
    duration_s: float


class LayerWorker:
    """One layer in a worker process; use as a context manager (always shut down).

    Args:
        config: the stack's config (the worker builds ``layer`` from it).
        layer: layer name, e.g. ``"mpc"``.
        rng_state: ``bit_generator.state`` of the generator the serial build
            handed this layer (:attr:`Stack.rng_states`).
    """

    def __init__(self, *, config: StackConfig, layer: str, rng_state: dict[str, Any]) -> None:
        self.layer = layer
        self.fallback_count = 0
        self._requests: deque[int] = deque()
        self._sent: tuple[Any, ...] = ()  # the inputs of the last request
        # Given two or more cores, the worker takes one and the loop the others
        # while the worker lives: left free, the scheduler moves a task woken by
        # the pipe onto its waker's core, and the two then share one core.
        cores = sorted(os.sched_getaffinity(0))
        self._loop_cores: set[int] | None = None
        core = None
        if len(cores) >= 2:
            core, self._loop_cores = cores[-1], set(cores)
        context = multiprocessing.get_context("spawn")
        self._connection, child = context.Pipe()
        self._process = context.Process(
            target=_serve, args=(child, config, layer, rng_state, core), name=f"layered_locomotion-{layer}", daemon=True
        )
        saved = {name: os.environ.get(name) for name in SINGLE_THREADED}
        os.environ.update(SINGLE_THREADED)  # the spawned interpreter starts with this environment
        try:
            self._process.start()
        finally:
            for name, value in saved.items():
                if value is None:
                    os.environ.pop(name, None)
                else:
                    os.environ[name] = value
        child.close()
        try:
            self._expect("ready", timeout_s=START_TIMEOUT_S)
        except BaseException:
            self.close()
            raise
        if core is not None:
            os.sched_setaffinity(0, set(cores[:-1]))  # restored by close()

    def __enter__(self) -> "LayerWorker":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _died(self) -> WorkerError:
        self._process.join(timeout=1.0)  # let the exit code arrive
        return WorkerError(f"{self.layer} worker process died (exit code {self._process.exitcode})")

    def _send(self, message: tuple) -> None:
        try:
            self._connection.send(message)
        except OSError:  # BrokenPipeError, ConnectionResetError: the worker is gone
            raise self._died() from None

    def _receive(self, timeout_s: float | None = None) -> tuple:
        waited = 0.0
        while not self._connection.poll(POLL_S):
            waited += POLL_S
            if not self._process.is_alive():
                raise self._died()
            if timeout_s is not None and waited >= timeout_s:
                raise WorkerError(f"{self.layer} worker process did not answer within {timeout_s:g} s")
        try:
            reply = self._connection.recv()
        except (EOFError, OSError):  # the pipe closed or was reset by the dying process
            raise self._died() from None
        if reply[0] == "error":
            raise WorkerError(f"{self.layer} worker: {reply[1]}")
        return reply

    def _expect(self, verb: str, *, timeout_s: float | None = None) -> tuple:
        reply = self._receive(timeout_s)
        if reply[0] != verb:
            raise WorkerError(f"{self.layer} worker answered {reply[0]!r} where {verb!r} was due")
        return reply

    def reset(self, *, initial_state: Any) -> None:
        """Reset the worker's layer (waits for it)."""
        self._send(("reset", initial_state))
        self._expect("done")
        self.fallback_count = 0

    def submit(self, *inputs: Any, tick: int, time: float) -> None:
        """Start ``layer.step(*inputs, tick=tick, time=time)`` in the worker.

        An input that is the very object sent last time (a held plan between
        planner calls) is not pickled again: the worker reuses its copy."""
        message = tuple(SAME if sent is given else given for sent, given in zip_longest(self._sent, inputs))
        self._sent = inputs
        self._send(("step", message, tick, time))
        self._requests.append(tick)

    def next_tick(self) -> int | None:
        """Tick of the oldest request whose output is not collected yet."""
        return self._requests[0] if self._requests else None

    def collect(self) -> WorkerOutput:
        """Wait for the oldest request's output.

        Raises:
            WorkerError: the worker died or its layer raised anything but a
                :class:`SolverError` (that one is returned, as the serial loop
                catches it).
        """
        self._requests.popleft()
        reply = self._receive()
        if reply[0] == "solver_error":
            _, message, problem, status, duration = reply
            error = SolverError("", problem=problem, status=status)
            error.args = (message,)  # the worker's full message, not re-wrapped
            return WorkerOutput(None, error, duration)
        _, output, self.fallback_count, duration = reply
        return WorkerOutput(output, None, duration)

    def close(self) -> None:
        """Stop the worker (politely, then by force) and give the loop back its
        cores; idempotent."""
        if self._loop_cores is not None:
            os.sched_setaffinity(0, self._loop_cores)
            self._loop_cores = None
        if self._process.is_alive():
            try:
                self._connection.send(("stop",))
            except (BrokenPipeError, OSError):
                pass
            self._process.join(timeout=5.0)
            if self._process.is_alive():
                self._process.terminate()
                self._process.join(timeout=5.0)
        self._connection.close()
