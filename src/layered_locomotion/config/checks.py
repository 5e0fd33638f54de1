"""Checks of a validated :class:`StackConfig` that need more than pydantic: the
robot loads, the scenario's bodies exist, the simulator applies every scenario
entry that is set. ``layered-locomotion validate`` runs them, and so does every
stack build (:func:`~layered_locomotion.scheduler.build_stack`), before anything runs."""

from __future__ import annotations

import re

from layered_locomotion.config.robot import ModelRobot
from layered_locomotion.config.stack import StackConfig
from layered_locomotion.exceptions import ConfigError, ModelError
from layered_locomotion.registry import LAYERS


def one_line(text: str) -> str:
    """``text`` with its line breaks and indentation folded into ``"; "``."""
    return "; ".join(part.strip() for part in re.split(r"\n+", text) if part.strip())


def check_config(config: StackConfig) -> None:
    """Everything short of running.

    Raises:
        ConfigError: with the path of the offending field.
    """
    sim = config.sim
    applied = type(sim).applies_scenario
    for entry in config.scenario.entries_set():
        if entry not in applied:
            raise ConfigError(
                f"sim kind {sim.kind!r} does not apply this (it applies: {', '.join(sorted(applied)) or 'nothing'})",
                path=f"scenario.{entry}",
            )
    if isinstance(config.robot, ModelRobot):
        try:
            config.robot.robot_model()
        except ModelError as error:
            raise ConfigError(one_line(str(error)), path="robot.name") from None
    for layer in LAYERS:
        getattr(config, layer).check(config, layer=layer)
