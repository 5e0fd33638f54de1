"""The whole stack's configuration and its YAML form."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml
from pydantic import Field, SerializeAsAny, ValidationError, field_validator

from layered_locomotion.config.layer import LayerConfig, StrictModel
from layered_locomotion.config.robot import FloatingMassRobot, RobotConfig
from layered_locomotion.config.scenario import ScenarioConfig
from layered_locomotion.config.schedule import ScheduleConfig
from layered_locomotion.exceptions import ConfigError, PluginError
from layered_locomotion.registry import LAYERS, config_class


class StackConfig(StrictModel):
    """A complete stack: robot, timing, one plugin per layer, and the scenario.

    Each layer entry is a mapping with a ``kind`` naming an installed plugin
    (``layered-locomotion plugins`` lists them) plus that plugin's options.
    """

    name: str = "stack"
    robot: RobotConfig = Field(default_factory=FloatingMassRobot)
    schedule: ScheduleConfig = Field(default_factory=ScheduleConfig)
    planner: SerializeAsAny[LayerConfig]
    mpc: SerializeAsAny[LayerConfig]
    wbc: SerializeAsAny[LayerConfig]
    sim: SerializeAsAny[LayerConfig]
    scenario: ScenarioConfig = Field(default_factory=ScenarioConfig)

    @field_validator(*LAYERS, mode="before")
    @classmethod
    def _resolve_plugin(cls, value: Any, info: Any) -> Any:
        if isinstance(value, LayerConfig):
            return value
        if not isinstance(value, Mapping):
            raise ValueError(f"expected a mapping with a 'kind', got {type(value).__name__}")
        if "kind" not in value:
            raise ValueError("missing 'kind' (run `layered-locomotion plugins` for the choices)")
        try:
            plugin_config = config_class(info.field_name, str(value["kind"]))
        except PluginError as error:
            raise ValueError(str(error)) from None
        return plugin_config.model_validate(dict(value))


def _format_errors(error: ValidationError, source: str) -> ConfigError:
    """One ConfigError naming every bad field by its dotted path."""
    problems = []
    for item in error.errors():
        path = ".".join(str(part) for part in item["loc"]) or "<root>"
        problems.append((path, item["msg"].removeprefix("Value error, ")))
    if len(problems) == 1:
        path, message = problems[0]
        return ConfigError(f"{message} (in {source})", path=path)
    listing = "\n".join(f"  {path}: {message}" for path, message in problems)
    return ConfigError(f"invalid config {source}:\n{listing}", path=problems[0][0])


def parse_override(assignment: str) -> tuple[list[str], Any]:
    """Split ``"mpc.horizon_knots=10"`` into ``(["mpc", "horizon_knots"], 10)``.

    The value is read as YAML, so numbers, booleans, lists and ``null`` work.
    """
    if "=" not in assignment:
        raise ConfigError(f"override {assignment!r} is not of the form dotted.key=value")
    key, raw = assignment.split("=", 1)
    parts = [p for p in key.strip().split(".") if p]
    if not parts:
        raise ConfigError(f"override {assignment!r} has an empty key")
    return parts, yaml.safe_load(raw)


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Set dotted keys in a nested mapping (creating intermediate mappings)."""
    for assignment in overrides:
        parts, value = parse_override(assignment)
        node = data
        for depth, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                raise ConfigError(
                    f"cannot set {'.'.join(parts)}: {'.'.join(parts[: depth + 1])} is not a mapping",
                    path=".".join(parts),
                )
            node = child
        node[parts[-1]] = value
    return data


def config_from_dict(data: Mapping[str, Any], *, source: str = "<dict>") -> StackConfig:
    """Validate a mapping into a :class:`StackConfig`, raising :class:`ConfigError`."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"invalid config {source}: top level must be a mapping")
    try:
        return StackConfig.model_validate(dict(data))
    except ValidationError as error:
        raise _format_errors(error, source) from None


def read_yaml(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f"config file {str(path)!r} is not valid YAML: {error}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {str(path)!r}: top level must be a mapping")
    return data


def load_config(path: str | Path, *, overrides: Sequence[str] = ()) -> StackConfig:
    """Read a YAML stack config, apply ``dotted.key=value`` overrides, validate it."""
    data = apply_overrides(read_yaml(path), overrides)
    return config_from_dict(data, source=str(path))


def dump_config(config: StackConfig) -> str:
    """YAML text that :func:`load_config` reads back into an equal config.

    Every layer's ``kind`` is written, defaults included.
    """
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)
