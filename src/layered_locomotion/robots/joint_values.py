"""Expanding per-joint settings of a description (a scalar, or joint-name patterns)
into one value per joint."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from fnmatch import fnmatchcase

from layered_locomotion.exceptions import ModelError


def expand_per_joint(
    value: float | Mapping[str, float] | None,
    joint_names: Sequence[str],
    *,
    what: str,
    default: Callable[[str], float] | None,
) -> dict[str, float]:
    """One value per joint from ``value``.

    Args:
        value: a scalar for all joints, or ``{pattern: value}`` where the last
            matching pattern wins (shell wildcards, case-sensitive), or ``None``.
        joint_names: the model's joints.
        what: the setting's name, for error messages.
        default: value of a joint no pattern matches; ``None`` makes that an error.

    Raises:
        ModelError: a pattern matches no joint, or a joint has no value and no default.
    """
    if isinstance(value, int | float):
        return {name: float(value) for name in joint_names}
    patterns = dict(value or {})
    unused = [p for p in patterns if not any(fnmatchcase(name, p) for name in joint_names)]
    if unused:
        raise ModelError(f"{what}: {unused} match no joint; joints: {list(joint_names)}")
    result: dict[str, float] = {}
    missing = []
    for name in joint_names:
        matches = [v for p, v in patterns.items() if fnmatchcase(name, p)]
        if matches:
            result[name] = float(matches[-1])
        elif default is not None:
            result[name] = float(default(name))
        else:
            missing.append(name)
    if missing:
        raise ModelError(f"{what}: no value for joints {missing} (add a '*' entry for a default)")
    return result
