"""Footstep lists (YAML) -> contact plan and CoM waypoints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from pydantic import Field, ValidationError, model_validator

from layered_locomotion.config.layer import StrictModel
from layered_locomotion.config.robot import Vector3
from layered_locomotion.exceptions import ConfigError, InfeasibleRequestError
from layered_locomotion.messages import ContactPhase, ContactPlan
from layered_locomotion.rotations import yaw_rotation

BUILTIN_PREFIX = "builtin:"
DATA_DIR = Path(__file__).resolve().parent.parent / "data"


class Footstep(StrictModel):
    """One placement of a contact.

    Attributes:
        position: contact frame origin [m].
        yaw: heading of the foot about the world z axis [rad].
        start: touchdown time [s].
        end: lift-off time [s]; ``null`` for a final placement that never lifts.
    """

    position: Vector3
    yaw: float = 0.0
    start: float = Field(ge=0.0)
    end: float | None = None

    @model_validator(mode="after")
    def _ordered(self) -> "Footstep":
        if self.end is not None and self.end <= self.start:
            raise ValueError(f"end ({self.end} s) must be after start ({self.start} s)")
        return self


class FootstepList(StrictModel):
    """Footsteps per contact name, in time order."""

    contacts: dict[str, list[Footstep]] = Field(min_length=1)

    @model_validator(mode="after")
    def _non_empty(self) -> "FootstepList":
        for name, steps in self.contacts.items():
            if not steps:
                raise ValueError(f"contact {name!r} has no footsteps")
            for index, step in enumerate(steps[:-1]):
                if step.end is None:
                    raise ValueError(f"contacts.{name}[{index}]: only the last footstep may omit 'end'")
        return self


def available_builtin_footsteps() -> list[str]:
    return sorted(p.stem.removesuffix("_footsteps") for p in DATA_DIR.glob("*_footsteps.yaml"))


def resolve_footsteps_path(reference: str) -> Path:
    """A path, or ``builtin:NAME`` for a footstep list shipped with the package."""
    if reference.startswith(BUILTIN_PREFIX):
        name = reference[len(BUILTIN_PREFIX):]
        path = DATA_DIR / f"{name}_footsteps.yaml"
        if not path.is_file():
            raise ConfigError(
                f"unknown built-in footsteps {name!r}; available: {', '.join(available_builtin_footsteps())}"
            )
        return path
    path = Path(reference)
    if not path.is_file():
        raise ConfigError(f"footsteps file {reference!r} does not exist")
    return path


def load_footsteps(reference: str) -> FootstepList:
    path = resolve_footsteps_path(reference)
    try:
        return FootstepList.model_validate(yaml.safe_load(path.read_text()))
    except (yaml.YAMLError, ValidationError) as error:
        raise ConfigError(f"invalid footsteps file {str(path)!r}: {error}") from None


def contact_plan_from_footsteps(footsteps: FootstepList, corners: dict[str, np.ndarray]) -> ContactPlan:
    """Build the contact plan; every planned contact must exist on the robot."""
    unknown = set(footsteps.contacts) - set(corners)
    if unknown:
        raise InfeasibleRequestError(
            f"footsteps name contacts {sorted(unknown)} that the robot does not have "
            f"(robot contacts: {sorted(corners)})"
        )
    missing = set(corners) - set(footsteps.contacts)
    if missing:
        raise InfeasibleRequestError(f"footsteps give no placement for robot contacts {sorted(missing)}")
    phases = {
        name: tuple(
            ContactPhase(
                start_time=step.start,
                end_time=np.inf if step.end is None else step.end,
                position=np.array(step.position),
                rotation=yaw_rotation(step.yaw),
            )
            for step in steps
        )
        for name, steps in footsteps.contacts.items()
    }
    return ContactPlan(phases=phases, corners={name: corners[name] for name in phases})


def all_contacts_intervals(plan: ContactPlan) -> list[tuple[float, float]]:
    """Time intervals during which every contact is on the ground (multiple support)."""
    events = sorted({p.start_time for ps in plan.phases.values() for p in ps} | {
        p.end_time for ps in plan.phases.values() for p in ps if np.isfinite(p.end_time)
    })
    intervals: list[tuple[float, float]] = []
    bounds = events + [np.inf]
    for begin, end in zip(bounds[:-1], bounds[1:]):
        probe = begin if not np.isfinite(end) else 0.5 * (begin + end)
        if all(plan.is_active(name, probe) for name in plan.contact_names):
            if intervals and intervals[-1][1] == begin:
                intervals[-1] = (intervals[-1][0], end)
            else:
                intervals.append((begin, end))
    return intervals


def mid_support_waypoints(plan: ContactPlan, *, height: float, final_hold_s: float = 1.0):
    """CoM waypoints: the mean contact position in the middle of each
    multiple-support interval, at ``height`` [m] above the contacts' mean height.
    An open final interval uses ``start + final_hold_s / 2``."""
    times, points = [], []
    for begin, end in all_contacts_intervals(plan):
        middle = 0.5 * (begin + (end if np.isfinite(end) else begin + final_hold_s))
        positions = np.array([plan.active_phase(n, middle).position for n in plan.contact_names])
        point = positions.mean(axis=0)
        point[2] += height
        times.append(middle)
        points.append(point)
    if not times:
        raise InfeasibleRequestError("the footsteps never put all contacts on the ground together")
    return np.array(times), np.array(points)
