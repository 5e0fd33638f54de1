"""The library's exception hierarchy: everything raised on purpose derives from
:class:`LayeredLocomotionError`, so callers can catch one base class and backend
exceptions (CasADi, MuJoCo, Pinocchio) never leak out unwrapped."""

from __future__ import annotations


class LayeredLocomotionError(Exception):
    """Base class of every error raised by layered_locomotion."""


class ConfigError(LayeredLocomotionError, ValueError):
    """A configuration is invalid. ``path`` names the offending field (dotted)."""

    def __init__(self, message: str, *, path: str | None = None) -> None:
        self.path = path
        super().__init__(f"{path}: {message}" if path else message)


class PluginError(LayeredLocomotionError, LookupError):
    """A plugin kind is unknown or its entry point cannot be loaded."""


class ModelError(LayeredLocomotionError, ValueError):
    """A robot model file, frame name or model description is missing or malformed."""


class SolverError(LayeredLocomotionError, RuntimeError):
    """A numerical solver failed.

    Attributes:
        problem: short name of the problem that failed (e.g. ``"nominal_mpc"``).
        status: the solver's own return status string.
    """

    def __init__(self, message: str, *, problem: str, status: str) -> None:
        self.problem = problem
        self.status = status
        super().__init__(f"{problem}: {message} (status: {status})")


class InfeasibleRequestError(LayeredLocomotionError, ValueError):
    """A request cannot be satisfied as stated (e.g. a footstep plan that ends
    before the requested duration, or a horizon shorter than one knot)."""


class WorkerError(LayeredLocomotionError, RuntimeError):
    """A layer's worker process (``schedule.parallel``) failed: it died, or its
    layer raised something other than a :class:`SolverError`. The message says
    which layer and what happened."""
