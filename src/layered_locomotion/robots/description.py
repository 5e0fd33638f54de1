"""Declarative robot description: where the model file is, which bodies touch the
ground, and the controller-facing constants (limits, gains, posture).

A description is plain data, validated by pydantic and usually read from a YAML
file in ``configs/robots/``; :class:`~layered_locomotion.robots.model.RobotModel`
turns it into matching MuJoCo and Pinocchio models.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, SerializeAsAny, ValidationError, field_validator

from layered_locomotion.exceptions import ModelError
from layered_locomotion.robots.sources import RobotSourceConfig

Vec3 = tuple[float, float, float]
"""A 3-vector, e.g. a point in a body frame [m]."""

_Limit = Annotated[float, Field(allow_inf_nan=True)]
PerJointLimit = _Limit | dict[str, _Limit]
"""A :data:`PerJointValue` that may be ``.inf`` (no limit)."""

PerJointValue = float | dict[str, float]
"""One value for every joint, or a mapping from joint-name patterns to values.

Patterns use shell wildcards (:func:`fnmatch.fnmatchcase`), e.g.
``{"*_calf_joint": 44.4, "*": 35.0}``; when several patterns match a joint the
one written last wins. A pattern that matches no joint is an error (it is almost
always a typo).
"""


class _Frozen(BaseModel):
    # NaN and ±inf are refused in every float field (a NaN offset or friction
    # would load and misbehave); torque limits opt back in to +inf (no limit).
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# --------------------------------------------------------------------------- contacts


class CollisionBox(_Frozen):
    """A box geom added to a contact body in MuJoCo (for contact with the floor)."""

    half_size: Vec3 = Field(description="Box half extents along the body axes [m].")
    pos: Vec3 = Field(default=(0.0, 0.0, 0.0), description="Box centre in the body frame [m].")
    name: str | None = Field(default=None, description="Geom name; default '<contact>_box<i>'.")

    @field_validator("half_size")
    @classmethod
    def _positive(cls, value: Vec3) -> Vec3:
        if min(value) <= 0.0:
            raise ValueError(f"half sizes must be positive, got {value}")
        return value


class ContactDescription(_Frozen):
    """One end effector that may touch the ground.

    The *contact frame* is the body frame of ``frame`` translated by ``offset`` (same
    orientation). ``corners`` are points in the contact frame: a single point for a
    point foot, the sole corners for a flat foot.
    """

    name: str = Field(min_length=1, description="Contact name, e.g. 'FL' or 'left_foot'.")
    frame: str = Field(
        min_length=1,
        description="MuJoCo body name; in Pinocchio the body frame of the same name.",
    )
    offset: Vec3 = Field(default=(0.0, 0.0, 0.0), description="Contact point in the body frame [m].")
    corners: tuple[Vec3, ...] = Field(
        default=((0.0, 0.0, 0.0),),
        min_length=1,
        description="Support points in the contact frame [m].",
    )
    collision_geoms: tuple[str, ...] | None = Field(
        default=None,
        description="MuJoCo geoms that make this contact; default: every colliding geom "
        "of the body (including the added collision boxes).",
    )
    collision_boxes: tuple[CollisionBox, ...] = Field(
        default=(), description="Boxes to add to the body in MuJoCo (typically for URDF feet)."
    )


class JointGains(_Frozen):
    """Joint PD gains for position-controlled tasks."""

    kp: PerJointValue = Field(description="Stiffness [N m/rad].")
    kd: PerJointValue = Field(description="Damping [N m s/rad].")


# --------------------------------------------------------------------------- robot


class RobotDescription(_Frozen):
    """Everything needed to build a :class:`RobotModel`.

    Joint names are the MuJoCo/URDF joint names; the free (floating-base) joint is
    implicit and never listed.
    """

    name: str = Field(min_length=1)
    source: SerializeAsAny[RobotSourceConfig] = Field(
        description="Where the model file is: a mapping whose ``kind`` names an installed robot source "
        "(entry-point group ``layered_locomotion.robot_source``)."
    )
    contacts: tuple[ContactDescription, ...] = Field(min_length=1)
    torque_limits: PerJointLimit | None = Field(
        default=None,
        description="Symmetric joint torque limits [N m]; joints not given keep the model's "
        "own limit (MJCF actuator ctrlrange, URDF effort).",
    )
    joint_gains: JointGains | None = None
    nominal_posture: dict[str, float] = Field(
        default_factory=dict,
        description="Joint-name pattern -> angle [rad]; joints not given are at 0.",
    )
    base_height: float | None = Field(
        default=None, description="Base height of the nominal configuration [m]; default: the model's."
    )
    friction: float = Field(
        default=1.0,
        gt=0.0,
        description="Foot/ground Coulomb friction coefficient assumed by controllers; also set "
        "as the sliding friction of the floor and of the contact geoms in MuJoCo, unless the "
        "scenario sets the ground's (scenario.ground.friction).",
    )
    ground_contact_bodies: tuple[str, ...] = Field(
        default=(),
        description="MuJoCo bodies besides the contacts' that may touch the ground without it "
        "counting as a fall (e.g. shins that brush the floor in a stance).",
    )
    replace_actuators: bool = Field(
        default=False,
        description="Replace the MJCF's actuators by one torque motor per joint.",
    )

    @field_validator("source", mode="before")
    @classmethod
    def _resolve_source(cls, value: Any) -> Any:
        from layered_locomotion.registry import resolve_kind

        return resolve_kind("robot_source", value)

    @field_validator("torque_limits")
    @classmethod
    def _no_nan_limit(cls, value: PerJointLimit | None) -> PerJointLimit | None:
        values = value.values() if isinstance(value, dict) else [] if value is None else [value]
        if any(v != v for v in values):
            raise ValueError("torque limits must be numbers or .inf (no limit), not NaN")
        return value

    @field_validator("contacts")
    @classmethod
    def _unique_contact_names(cls, value: tuple[ContactDescription, ...]) -> tuple[ContactDescription, ...]:
        names = [c.name for c in value]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"duplicate contact names: {duplicates}")
        return value

    @classmethod
    def from_dict(cls, data: Any, *, origin: str = "<dict>") -> RobotDescription:
        """Validate ``data``; ``origin`` names the data's source in error messages."""
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            problems = "; ".join(
                f"{'.'.join(str(part) for part in error['loc']) or '<root>'}: {error['msg']}" for error in exc.errors()
            )
            raise ModelError(f"invalid robot description {origin}: {problems}") from exc

    @classmethod
    def from_yaml(cls, path: str | Path) -> RobotDescription:
        """Read a description from a YAML file.

        Raises:
            ModelError: the file is missing, is not valid YAML, or does not describe a robot.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError as exc:
            raise ModelError(f"robot description file not found: {path}") from exc
        except OSError as exc:
            raise ModelError(f"cannot read robot description {path}: {exc}") from exc
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ModelError(f"malformed YAML in robot description {path}: {exc}") from exc
        if not isinstance(data, dict):
            raise ModelError(
                f"robot description {path} must be a YAML mapping, got {type(data).__name__}"
            )
        return cls.from_dict(data, origin=str(path))
