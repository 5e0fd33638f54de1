"""Plugin registry: layer implementations are found through entry points.

Each entry point in a group ``layered_locomotion.<layer>`` names a *light*
pydantic config class (a :class:`~layered_locomotion.config.layer.LayerConfig`
subclass whose ``kind`` is a ``Literal``). Importing it must not import heavy
dependencies; the implementation is imported by ``config.build(context)`` only
when a stack is built. Built-in layers are registered exactly like third-party
ones, in this project's ``pyproject.toml``.
"""

from __future__ import annotations

from functools import lru_cache
from importlib.metadata import EntryPoint, entry_points
from typing import TYPE_CHECKING

from layered_locomotion.exceptions import PluginError

if TYPE_CHECKING:
    from layered_locomotion.config.layer import LayerConfig

LAYERS: tuple[str, ...] = ("planner", "mpc", "wbc", "sim")
"""The layer slots of a stack, in the order they fire within a tick."""


def group_name(layer: str) -> str:
    """Entry-point group of a layer, e.g. ``layered_locomotion.mpc``."""
    if layer not in LAYERS:
        raise PluginError(f"unknown layer {layer!r}; layers are {', '.join(LAYERS)}")
    return f"layered_locomotion.{layer}"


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
    """Sorted kinds installed for ``layer``."""
    return sorted(_entry_points(layer))


@lru_cache(maxsize=None)
def _config_class(layer: str, kind: str) -> type["LayerConfig"]:
    from layered_locomotion.config.layer import LayerConfig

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
    if not (isinstance(loaded, type) and issubclass(loaded, LayerConfig)):
        raise PluginError(
            f"{layer} plugin {kind!r} ({points[kind].value}) is not a LayerConfig subclass"
        )
    declared = loaded.model_fields["kind"].default
    if declared != kind:
        raise PluginError(
            f"{layer} plugin registered as {kind!r} declares kind {declared!r}"
        )
    return loaded


def config_class(layer: str, kind: str) -> type["LayerConfig"]:
    """The config class registered for ``kind`` in ``layer``.

    Raises:
        PluginError: unknown kind (the message lists the installed kinds) or
            a plugin that cannot be loaded.
    """
    group_name(layer)
    return _config_class(layer, kind)
