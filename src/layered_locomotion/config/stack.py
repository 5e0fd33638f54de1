"""The whole stack's configuration and its YAML form."""

from __future__ import annotations

import copy
import difflib
import re
import types
import typing
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml
from pydantic import BaseModel, Field, SerializeAsAny, ValidationError, field_validator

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


OVERRIDE_FLAG = "--set"
_KEY_PART = re.compile(r"[A-Za-z_][A-Za-z0-9_]*|[0-9]+")


@dataclass(frozen=True)
class Override:
    """One ``--set dotted.key=value`` assignment, parsed."""

    text: str
    parts: tuple[str, ...]
    value: Any

    @property
    def key(self) -> str:
        return ".".join(self.parts)

    def touches(self, path: str) -> bool:
        """Whether an error at ``path`` may come from this assignment (one is a
        dotted prefix of the other)."""
        a, b = path + ".", self.key + "."
        return a.startswith(b) or b.startswith(a)


def yaml_problem(error: yaml.YAMLError) -> str:
    """A YAML error on one line: the problem and where."""
    problem = getattr(error, "problem", None) or str(error).splitlines()[0]
    mark = getattr(error, "problem_mark", None)
    return f"{problem} at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else problem


def parse_override(assignment: str) -> Override:
    """Parse ``"mpc.horizon_knots=10"``; the value is read as YAML, so numbers,
    booleans, lists, mappings and ``null`` work. Key parts are names, or list
    indices (``scenario.pushes.0.force``).

    Raises:
        ConfigError: no ``=``, a malformed key (``mpc..horizon_knots``), or a
            value that is not YAML (``[1,``).
    """
    if "=" not in assignment:
        raise ConfigError(f"{OVERRIDE_FLAG} {assignment!r}: not of the form dotted.key=value")
    key, raw = assignment.split("=", 1)
    key = key.strip()
    parts = tuple(key.split("."))
    if not all(_KEY_PART.fullmatch(part) for part in parts):
        raise ConfigError(
            f"{OVERRIDE_FLAG} {assignment!r}: malformed key {key!r} (dotted names, e.g. mpc.horizon_knots)"
        )
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError as error:
        raise ConfigError(f"{OVERRIDE_FLAG} {assignment!r}: the value is not valid YAML ({yaml_problem(error)})") from None
    return Override(assignment, parts, value)


def merged(old: Any, new: Any) -> Any:
    """``new`` merged into ``old`` when both are mappings of the same ``kind``
    (recursively); otherwise ``new`` (a mapping of another kind replaces the old
    one: its options belong to another class)."""
    if isinstance(old, Mapping) and isinstance(new, Mapping) and new.get("kind", old.get("kind")) == old.get("kind"):
        return {**old, **{key: merged(old.get(key), value) for key, value in new.items()}}
    return new


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Set dotted keys in a nested mapping (creating intermediate mappings).

    A mapping value is merged into the mapping already there (the file's
    values), so ``schedule.rates={mpc: 50}`` changes the MPC rate only.
    """
    for assignment in overrides:
        override = parse_override(assignment)
        node: Any = data
        for depth, part in enumerate(override.parts):
            last = depth == len(override.parts) - 1
            where = ".".join(override.parts[: depth + 1])
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ConfigError(
                        f"{OVERRIDE_FLAG} {assignment!r}: {where} is not an index of a list of {len(node)}",
                        path=override.key,
                    )
                index: Any = int(part)
            elif isinstance(node, dict):
                if part.isdigit() and part not in node:
                    raise ConfigError(
                        f"{OVERRIDE_FLAG} {assignment!r}: {'.'.join(override.parts[:depth]) or 'the config'} "
                        f"is not a list (no item {part})",
                        path=override.key,
                    )
                index = part
            else:
                raise ConfigError(
                    f"{OVERRIDE_FLAG} {assignment!r}: {'.'.join(override.parts[:depth])} is not a mapping",
                    path=override.key,
                )
            if last:
                node[index] = merged(node[index] if isinstance(node, list) else node.get(index), override.value)
            else:
                child = node[index] if isinstance(node, list) else node.get(index)
                if child is None:
                    child = node[index] = {}
                node = child
    return data


def _kind_of(model: type[BaseModel]) -> Any:
    field = model.model_fields.get("kind")
    return None if field is None else field.default


def _models_in(annotation: Any) -> tuple[bool, list[type[BaseModel]]]:
    """(is a sequence, the model classes) an annotation holds."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _models_in(typing.get_args(annotation)[0])
    if origin in (list, tuple):
        args = [a for a in typing.get_args(annotation) if a is not Ellipsis]
        models = [m for arg in args for m in _models_in(arg)[1]]
        return True, models
    if origin in (typing.Union, types.UnionType):
        return False, [m for arg in typing.get_args(annotation) for m in _models_in(arg)[1]]
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return False, [annotation]
    return False, []


def _path_part(part: Any) -> str:
    """A key as it reads in a dotted path; quoted unless it is a plain name or index."""
    text = str(part)
    return text if _KEY_PART.fullmatch(text) else repr(text)


def _resolve_location(loc: Sequence[Any], data: Any) -> tuple[str, type[BaseModel] | None]:
    """The dotted path of a pydantic error location without the union tags
    pydantic inserts (``robot.model.name`` -> ``robot.name``), and the model
    class that holds the last key (None if unknown)."""
    clean: list[str] = []
    models: list[type[BaseModel]] = [StackConfig]
    sequence = False
    owner: type[BaseModel] | None = None
    value = data
    for part in loc:
        if sequence and isinstance(part, int):
            clean.append(_path_part(part))
            value = value[part] if isinstance(value, list) and part < len(value) else None
            sequence = False
            continue
        if len(models) > 1:
            tagged = [m for m in models if _kind_of(m) == part]
            if tagged:  # pydantic's tag of a discriminated union, not a key
                models = tagged
                continue
            if isinstance(value, Mapping):
                models = [m for m in models if _kind_of(m) == value.get("kind")] or models
        clean.append(_path_part(part))
        owner = models[0] if models else None
        sequence, models = False, []
        child = value.get(part) if isinstance(value, Mapping) else None
        if owner is StackConfig and part in LAYERS:
            kind = child.get("kind") if isinstance(child, Mapping) else None
            try:
                models = [config_class(str(part), str(kind))]
            except PluginError:
                models = []
        elif owner is not None and part in owner.model_fields:
            sequence, models = _models_in(owner.model_fields[part].annotation)
        value = child
    return ".".join(clean) or "<root>", owner


def _problem(item: Mapping[str, Any], data: Any) -> tuple[str, str]:
    """(dotted path, message) of one pydantic error, with a "did you mean" for unknown keys."""
    path, owner = _resolve_location(item["loc"], data)
    message = item["msg"].removeprefix("Value error, ")
    if item["type"] == "extra_forbidden" and item["loc"]:
        key = str(item["loc"][-1])
        known = sorted(owner.model_fields) if owner is not None else []
        close = difflib.get_close_matches(key, known, n=1)
        message = f"unknown key {key!r}" + (f" (did you mean {close[0]!r}?)" if close else f"; keys: {', '.join(known)}" if known else "")
    elif item["type"] == "finite_number":
        message = "must be a finite number (got NaN or inf)"
    elif item["type"] in ("model_type", "model_attributes_type", "dict_type"):
        message = f"must be a mapping, got {type(item.get('input')).__name__}"
    return path, message


def _format_errors(error: ValidationError, source: str, data: Any, overrides: Sequence[Override] = ()) -> ConfigError:
    """One single-line ConfigError naming every bad field by its dotted path and
    where its value came from (the file, or a ``--set``)."""
    problems = []
    for item in error.errors():
        path, message = _problem(item, data)
        blamed = [o.text for o in overrides if o.touches(path)]
        origin = "from " + ", ".join(f"{OVERRIDE_FLAG} {text!r}" for text in blamed) if blamed else f"in {source}"
        problems.append((path, message, origin))
    if len(problems) == 1:
        path, message, origin = problems[0]
        return ConfigError(f"{message} ({origin})", path=path)
    listing = "; ".join(f"{path}: {message} ({origin})" for path, message, origin in problems)
    return ConfigError(f"{len(problems)} problems: {listing}", path=problems[0][0])


def config_from_dict(
    data: Mapping[str, Any], *, source: str = "<dict>", overrides: Sequence[Override] = ()
) -> StackConfig:
    """Validate a mapping into a :class:`StackConfig`, raising :class:`ConfigError`."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"invalid config {source}: top level must be a mapping")
    try:
        return StackConfig.model_validate(dict(data))
    except ValidationError as error:
        raise _format_errors(error, source, data, overrides) from None


def read_yaml(path: str | Path) -> dict[str, Any]:
    """The mapping in a YAML file, or a one-line :class:`ConfigError` naming the file."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"config file {str(path)!r} is a directory, not a YAML file")
    if not path.exists():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    try:
        raw = path.read_bytes()
    except OSError as error:
        raise ConfigError(f"config file {str(path)!r} cannot be read: {error.strerror or error}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(
            f"config file {str(path)!r} is not UTF-8 text (byte {error.start}: {raw[error.start:error.start + 1]!r})"
        ) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError(f"config file {str(path)!r} is not valid YAML: {yaml_problem(error)}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {str(path)!r}: top level must be a mapping, got {type(data).__name__}")
    return data


def load_config(path: str | Path, *, overrides: Sequence[str] = ()) -> StackConfig:
    """Read a YAML stack config, apply ``dotted.key=value`` overrides, validate it.

    An override that swaps a layer's ``kind`` (``--set mpc.kind=nominal``)
    drops the file's options of that layer that the new kind does not have
    (e.g. the stable MPC's ``adaptation_gain``), with a warning naming them;
    options given by ``--set`` are never dropped.
    """
    parsed = [parse_override(text) for text in overrides]
    original = read_yaml(path)
    data = apply_overrides(copy.deepcopy(original), overrides)
    _drop_options_of_a_swapped_kind(original, data, parsed)
    return config_from_dict(data, source=str(path), overrides=parsed)


def with_kind(layer_options: Mapping[str, Any], *, layer: str, kind: str) -> dict[str, Any]:
    """A layer's options with its ``kind`` set to ``kind``, keeping only the
    options that kind has (e.g. the stable MPC's ``soft_constraints`` go when
    an experiment runs the nominal MPC on the same stack).

    Raises:
        PluginError: ``kind`` is not an installed plugin of ``layer``.
    """
    fields = set(config_class(layer, kind).model_fields)
    return {**{key: value for key, value in layer_options.items() if key in fields}, "kind": kind}


class KindSwapWarning(UserWarning):
    """Options of a layer were dropped because ``--set`` changed its kind."""


def _drop_options_of_a_swapped_kind(original: Mapping[str, Any], data: dict[str, Any], overrides) -> None:
    for layer in LAYERS:
        if not any(o.parts == (layer, "kind") for o in overrides):
            continue
        before, after = original.get(layer), data.get(layer)
        if not (isinstance(before, Mapping) and isinstance(after, dict)) or before.get("kind") == after.get("kind"):
            continue
        try:
            fields = set(config_class(layer, str(after.get("kind"))).model_fields)
        except PluginError:
            return  # the unknown kind is reported by validation
        given = {o.parts[1] for o in overrides if len(o.parts) > 1 and o.parts[0] == layer}
        dropped = sorted(key for key in after if key not in fields and key not in given and key in before)
        for key in dropped:
            del after[key]
        if dropped:
            warnings.warn(
                f"{layer}.kind {before.get('kind')!r} -> {after.get('kind')!r}: dropped the file's "
                f"{before.get('kind')}-only options {', '.join(f'{layer}.{k}' for k in dropped)}",
                KindSwapWarning, stacklevel=3,
            )


def dump_config(config: StackConfig) -> str:
    """YAML text that :func:`load_config` reads back into an equal config.

    Every layer's ``kind`` is written, defaults included.
    """
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)
