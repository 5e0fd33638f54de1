"""Plugin registry: layer implementations, terrain kinds and robot-model
sources are found through entry points.

Each entry point in a group ``layered_locomotion.<group>`` names a *light*
pydantic config class whose ``kind`` is a ``Literal`` equal to the entry
point's name, a subclass of the group's base class:

* the layers (``planner``, ``mpc``, ``wbc``, ``sim``):
  :class:`~layered_locomotion.config.layer.LayerConfig`;
* ``terrain``: :class:`~layered_locomotion.config.scenario.TerrainConfig`
  (``scenario.terrain``);
* ``robot_source``: :class:`~layered_locomotion.robots.sources.RobotSourceConfig`
  (the ``source`` of a robot description).

Importing a config class must not import heavy dependencies; the
implementation is imported by its ``build``/``locate`` only when used.
Built-in kinds are registered exactly like third-party ones, in this
project's ``pyproject.toml``.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from functools import lru_cache
from importlib.metadata import EntryPoint, entry_points

from pydantic import BaseModel

from layered_locomotion.exceptions import PluginError

LAYERS: tuple[str, ...] = ("planner", "mpc", "wbc", "sim")
"""The layer slots of a stack, in the order they fire within a tick."""

EXTENSIONS: tuple[str, ...] = ("terrain", "robot_source")
"""The other plugin groups: terrain kinds and robot-model sources."""

_BASE_CLASSES: dict[str, tuple[str, str]] = {
    **{layer: ("layered_locomotion.config.layer", "LayerConfig") for layer in LAYERS},
    "terrain": ("layered_locomotion.config.scenario", "TerrainConfig"),
    "robot_source": ("layered_locomotion.robots.sources", "RobotSourceConfig"),
}


def group_name(layer: str) -> str:
    """Entry-point group of a layer or extension, e.g. ``layered_locomotion.mpc``."""
    if layer not in _BASE_CLASSES:
        raise PluginError(f"unknown plugin group {layer!r}; groups are {', '.join(_BASE_CLASSES)}")
    return f"layered_locomotion.{layer}"


def base_class(layer: str) -> type[BaseModel]:
    """The class every config of ``layer``'s group subclasses."""
    group_name(layer)
    module, name = _BASE_CLASSES[layer]
    return getattr(importlib.import_module(module), name)


@lru_cache(maxsize=None)
def _entry_points(layer: str) -> dict[str, EntryPoint]:
    found: dict[str, EntryPoint] = {}
    for entry_point in entry_points(group=group_name(layer)):
        found.setdefault(entry_point.name, entry_point)
    return found


def refresh() -> None:
    """Forget cached entry points (after installing a plugin at run time)."""
    _entry_points.cache_clear()
    _config_class.cache_clear()


def installed_kinds(layer: str) -> list[str]:
    """Sorted kinds installed for ``layer`` (a layer or an extension group)."""
    group_name(layer)
    return sorted(_entry_points(layer))


@lru_cache(maxsize=None)
def _config_class(layer: str, kind: str) -> type[BaseModel]:
    base = base_class(layer)
    points = _entry_points(layer)
    if kind not in points:
        raise PluginError(
            f"unknown {layer} kind {kind!r}; installed kinds: {', '.join(sorted(points)) or '(none)'}"
        )
    try:
        loaded = points[kind].load()
    except Exception as error:  # a broken third-party plugin must not look like our bug
        raise PluginError(
            f"{layer} plugin {kind!r} ({points[kind].value}) failed to load: {error}"
        ) from error
    if not (isinstance(loaded, type) and issubclass(loaded, base)):
        raise PluginError(
            f"{layer} plugin {kind!r} ({points[kind].value}) is not a {base.__name__} subclass"
        )
    declared = loaded.model_fields["kind"].default
    if declared != kind:
        raise PluginError(
            f"{layer} plugin registered as {kind!r} declares kind {declared!r}"
        )
    return loaded


def config_class(layer: str, kind: str) -> type[BaseModel]:
    """The config class registered for ``kind`` in ``layer`` (a layer or an
    extension group).

    Raises:
        PluginError: unknown kind (the message lists the installed kinds) or
            a plugin that cannot be loaded.
    """
    group_name(layer)
    return _config_class(layer, kind)


def resolve_kind(layer: str, value: object) -> BaseModel:
    """A config of ``layer``'s group from a mapping with a ``kind`` (or the
    config itself): the pydantic ``before`` validator of fields that hold a
    plugin's config.

    Raises:
        ValueError: not a mapping, no ``kind``, or an unknown kind (the
            message lists the installed ones); pydantic reports it at the field.
    """
    if isinstance(value, base_class(layer)):
        return value
    if not isinstance(value, Mapping):
        raise ValueError(f"expected a mapping with a 'kind', got {type(value).__name__}")
    if "kind" not in value:
        raise ValueError(f"missing 'kind'; installed kinds: {', '.join(installed_kinds(layer)) or '(none)'}")
    try:
        plugin_config = config_class(layer, str(value["kind"]))
    except PluginError as error:
        raise ValueError(str(error)) from None
    return plugin_config.model_validate(dict(value))
