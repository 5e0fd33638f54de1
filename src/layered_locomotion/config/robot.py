"""Robot descriptions usable by a stack."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal, Union

import numpy as np
from pydantic import Field, PositiveFloat, field_validator

from layered_locomotion.config.layer import StrictModel

if TYPE_CHECKING:
    from layered_locomotion.robots import RobotModel

Vector3 = tuple[float, float, float]


def rectangle_corners(length: float, width: float) -> list[Vector3]:
    """Corners of a rectangular sole centred on the contact frame [m]."""
    half_l, half_w = length / 2.0, width / 2.0
    return [(half_l, half_w, 0.0), (half_l, -half_w, 0.0), (-half_l, -half_w, 0.0), (-half_l, half_w, 0.0)]


class ContactSpec(StrictModel):
    """A contact of the reduced model.

    Attributes:
        name: contact name (matches the footstep plan).
        corners: corner positions in the contact frame [m]; one ``[0, 0, 0]`` for a point foot.
    """

    name: str
    corners: list[Vector3] = Field(default_factory=lambda: rectangle_corners(0.2, 0.1), min_length=1)

    def corner_array(self) -> np.ndarray:
        return np.array(self.corners, dtype=float)


class FloatingMassRobot(StrictModel):
    """A floating mass with massless feet: the reduced (centroidal) model.

    Attributes:
        mass: total mass [kg].
        friction: Coulomb friction coefficient of every contact.
        contacts: the feet and their corners.
    """

    kind: Literal["floating_mass"] = "floating_mass"
    name: str = "floating_mass"
    mass: PositiveFloat = 56.7
    friction: PositiveFloat = 0.33
    contacts: list[ContactSpec] = Field(
        default_factory=lambda: [ContactSpec(name="left_foot"), ContactSpec(name="right_foot")],
        min_length=1,
    )

    @field_validator("contacts")
    @classmethod
    def _unique_names(cls, contacts: list[ContactSpec]) -> list[ContactSpec]:
        names = [c.name for c in contacts]
        if len(set(names)) != len(names):
            raise ValueError(f"contact names must be unique, got {names}")
        return contacts

    @property
    def contact_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.contacts)

    def corners(self) -> dict[str, np.ndarray]:
        """Contact name -> corner positions in the contact frame [m], (n, 3)."""
        return {c.name: c.corner_array() for c in self.contacts}


def robot_corners(robot: object) -> dict[str, np.ndarray]:
    """Contact name -> corners in the contact frame [m] of any robot description
    that implements ``corners()``."""
    from layered_locomotion.exceptions import ConfigError

    corners = getattr(robot, "corners", None)
    if not callable(corners):
        raise ConfigError(f"robot {type(robot).__name__} does not describe contact corners", path="robot")
    return corners()


@lru_cache(maxsize=None)
def _cached_robot_model(name: str, cwd: str) -> "RobotModel":
    # Keyed by the working directory too: relative model paths resolve against it.
    from layered_locomotion.robots import load_robot

    return load_robot(name)


class ModelRobot(StrictModel):
    """A full robot model: MuJoCo + Pinocchio from one description YAML.

    Validating this config imports neither MuJoCo nor Pinocchio; the model is
    loaded on first use (:meth:`robot_model`, :attr:`mass`, ...) and cached, one
    :class:`~layered_locomotion.robots.RobotModel` per name and working
    directory per process. Layers that mutate the returned model must copy it.

    Attributes:
        name: robot name (``configs/robots/<name>.yaml``) or a YAML path.
    """

    kind: Literal["model"] = "model"
    name: str = Field(min_length=1)

    def robot_model(self) -> "RobotModel":
        """The loaded (cached) robot model.

        Raises:
            ModelError: unknown robot or model file that does not load.
        """
        return _cached_robot_model(self.name, str(Path.cwd()))

    @property
    def mass(self) -> float:
        """Total mass of the model [kg]."""
        return self.robot_model().mass

    @property
    def friction(self) -> float:
        """Friction coefficient the controllers assume."""
        return self.robot_model().friction

    @property
    def contact_names(self) -> tuple[str, ...]:
        return self.robot_model().contact_names

    def corners(self) -> dict[str, np.ndarray]:
        """Contact name -> corner positions in the contact frame [m], (n, 3)."""
        return self.robot_model().corners()


RobotConfig = Annotated[Union[FloatingMassRobot, ModelRobot], Field(discriminator="kind")]
