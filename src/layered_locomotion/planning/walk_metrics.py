"""How a walk went, from a run's recorded time series: steps made, foothold
errors, angular momentum and CoM tracking."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from layered_locomotion.planning.walk_pattern import PlannedStep

SETTLE_S = 0.1
"""A step's achieved foothold is where its foot is this long after the planned touchdown [s]."""


class WalkingSummary(NamedTuple):
    """Attributes:
        steps_completed: planned steps whose foot is on the ground
            ``SETTLE_S`` after its planned touchdown, within the run.
        foothold_error_max_m, foothold_error_mean_m: horizontal distance [m]
            between planned and achieved footholds of the completed steps
            (``None`` when no step completed).
        angular_momentum_per_mass_max: largest ``‖h_ang‖ / m`` [m²/s].
        com_error_max_m: largest distance [m] between the CoM and its reference.
    """

    steps_completed: int
    foothold_error_max_m: float | None
    foothold_error_mean_m: float | None
    angular_momentum_per_mass_max: float
    com_error_max_m: float

    def as_dict(self) -> dict[str, int | float | None]:
        return self._asdict()


def walking_summary(log: Mapping[str, np.ndarray], steps: Sequence[PlannedStep], *, mass: float) -> WalkingSummary:
    """The :class:`WalkingSummary` of ``log`` (``time``, ``com``,
    ``com_reference``, ``angular_momentum``, ``contact/<name>``,
    ``active/<name>``) for the planned ``steps``; ``mass``: robot mass [kg]."""
    time = np.asarray(log["time"], dtype=float)
    errors = []
    for step in steps:
        settled = step.touchdown_time + SETTLE_S
        if time.size == 0 or settled > time[-1]:
            continue
        row = int(np.searchsorted(time, settled))
        if not log[f"active/{step.contact}"][row]:
            continue
        errors.append(float(np.linalg.norm(log[f"contact/{step.contact}"][row][:2] - step.end[:2])))
    angular = np.linalg.norm(np.asarray(log["angular_momentum"], dtype=float), axis=1) / mass
    com_error = np.linalg.norm(np.asarray(log["com"], float) - np.asarray(log["com_reference"], float), axis=1)
    return WalkingSummary(
        steps_completed=len(errors),
        foothold_error_max_m=max(errors) if errors else None,
        foothold_error_mean_m=float(np.mean(errors)) if errors else None,
        angular_momentum_per_mass_max=float(np.nanmax(angular)) if angular.size else 0.0,
        com_error_max_m=float(np.nanmax(com_error)) if np.isfinite(com_error).any() else 0.0,
    )
