"""Configuration: one pydantic ``StackConfig`` read from YAML."""

from layered_locomotion.config.layer import BuildContext, LayerConfig, StrictModel
from layered_locomotion.config.schedule import ScheduleConfig
from layered_locomotion.config.stack import StackConfig, load_config, dump_config

__all__ = [
    "BuildContext",
    "LayerConfig",
    "ScheduleConfig",
    "StackConfig",
    "StrictModel",
    "dump_config",
    "load_config",
]
