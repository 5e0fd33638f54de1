"""Finding robot descriptions by name (``configs/robots/<name>.yaml``) or path."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from layered_locomotion.exceptions import ModelError
from layered_locomotion.robots.description import RobotDescription
from layered_locomotion.robots.model import RobotModel

ROBOT_PATH_VARIABLE = "LAYERED_LOCOMOTION_ROBOT_PATH"
"""Environment variable: extra folders of robot YAML files (``os.pathsep``-separated),
searched before the defaults."""

_REPO_CONFIGS = Path(__file__).resolve().parents[3] / "configs" / "robots"


def robot_config_dirs() -> list[Path]:
    """Folders searched for ``<name>.yaml``, in priority order: the folders of
    ``$LAYERED_LOCOMOTION_ROBOT_PATH``, ``./configs/robots``, and the repository's
    ``configs/robots`` (when running from a source checkout)."""
    extra = [Path(p) for p in os.environ.get(ROBOT_PATH_VARIABLE, "").split(os.pathsep) if p]
    dirs: list[Path] = []
    for folder in (*extra, Path.cwd() / "configs" / "robots", _REPO_CONFIGS):
        folder = folder.expanduser().resolve()
        if folder.is_dir() and folder not in dirs:
            dirs.append(folder)
    return dirs


def available_robots(*, search_dirs: Sequence[Path] | None = None) -> list[str]:
    """Names of the robot descriptions found in ``search_dirs`` (default: :func:`robot_config_dirs`)."""
    dirs = robot_config_dirs() if search_dirs is None else [Path(d) for d in search_dirs]
    return sorted({p.stem for d in dirs if d.is_dir() for p in d.glob("*.yaml")})


def _looks_like_path(name_or_path: str | Path) -> bool:
    text = str(name_or_path)
    return isinstance(name_or_path, Path) or text.endswith((".yaml", ".yml")) or os.sep in text or "/" in text


def find_robot_description(name_or_path: str | Path, *, search_dirs: Sequence[Path] | None = None) -> Path:
    """Path of the YAML description ``name_or_path`` refers to.

    A value that ends in ``.yaml``/``.yml`` or contains a path separator is a path
    (relative to the working directory); anything else is a robot name.

    Raises:
        ModelError: no such file, or an unknown name (the message lists the known ones).
    """
    if _looks_like_path(name_or_path):
        path = Path(name_or_path).expanduser()
        if not path.is_file():
            raise ModelError(f"robot description file not found: {path} (resolved to {path.absolute()})")
        return path
    dirs = robot_config_dirs() if search_dirs is None else [Path(d) for d in search_dirs]
    for folder in dirs:
        candidate = folder / f"{name_or_path}.yaml"
        if candidate.is_file():
            return candidate
    raise ModelError(
        f"unknown robot {str(name_or_path)!r}; available: {available_robots(search_dirs=dirs)} "
        f"(searched {[str(d) for d in dirs]})"
    )


def load_robot(name_or_path: str | Path, *, search_dirs: Sequence[Path] | None = None) -> RobotModel:
    """Build the :class:`RobotModel` of a robot name (``configs/robots/<name>.yaml``)
    or of a YAML description path.

    Relative model paths inside the YAML resolve against the working directory.

    Raises:
        ModelError: unknown name, missing or malformed YAML/model file, unknown frame, ...
    """
    path = find_robot_description(name_or_path, search_dirs=search_dirs)
    return RobotModel.from_description(RobotDescription.from_yaml(path))
