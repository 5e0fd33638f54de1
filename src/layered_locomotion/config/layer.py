"""Base class of every layer plugin's config, and what a build receives."""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict

if TYPE_CHECKING:
    from layered_locomotion.config.robot import RobotConfig
    from layered_locomotion.config.scenario import ScenarioConfig
    from layered_locomotion.config.stack import StackConfig


class StrictModel(BaseModel):
    """Pydantic model that rejects unknown keys, NaN and ±inf in every float
    field (a NaN speed or push would otherwise run and fail silently), and is
    immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class LayerConfig(StrictModel):
    """Light config of one layer implementation.

    Subclasses declare ``kind: Literal["name"] = "name"`` and their options, and
    implement :meth:`build`, importing the heavy implementation inside it so that
    reading a config never imports CasADi, MuJoCo or Pinocchio.
    """

    kind: str

    applies_scenario: ClassVar[frozenset[str]] = frozenset()
    """Simulators: the ``scenario`` entries this backend applies (``"pushes"``,
    ``"payload"``, ``"terrain"``, ``"ground"``, ``"com_force"``). A stack whose
    scenario sets an entry its simulator does not apply is refused at validation,
    never ignored silently."""

    measures_base: ClassVar[bool] = False
    """Simulators: the measured state carries the floating base's pose and
    velocity (``RobotState.qpos``/``qvel``)."""

    @abstractmethod
    def build(self, context: "BuildContext") -> Any:
        """Construct the layer implementation."""

    def check(self, stack: "StackConfig", *, layer: str) -> None:
        """Checks that need more than this config (e.g. the loaded robot), run by
        ``validate`` and before a stack is built; raise
        :class:`~layered_locomotion.exceptions.ConfigError` with the field path.
        ``layer`` is the stack field holding this config. May import heavy modules."""


@dataclass(frozen=True)
class BuildContext:
    """Everything a layer may need at construction.

    Attributes:
        robot: the robot description of the stack.
        scenario: disturbances and terrain of the run.
        base_dt: scheduler base period [s].
        period_ticks: this layer's period in base ticks.
        rng: the stack's seeded generator (the only source of randomness).
    """

    robot: "RobotConfig"
    scenario: "ScenarioConfig"
    base_dt: float
    period_ticks: int
    rng: np.random.Generator

    @property
    def layer_dt(self) -> float:
        """This layer's period [s]."""
        return self.base_dt * self.period_ticks
