"""A fake installed distribution for testing plugins without pip: a package
folder and its ``.dist-info`` (metadata and entry points) in one directory."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping


def write_distribution(
    root: Path,
    *,
    package: str,
    modules: Mapping[str, str],
    entry_points: Mapping[str, Mapping[str, str]],
    version: str = "0.1",
) -> Path:
    """Write package ``package`` (``modules``: module name -> source; an empty
    ``__init__`` is added) and its ``.dist-info`` under ``root``, whose
    ``entry_points`` map a group to ``{name: "module:attribute"}``. Put ``root``
    on ``sys.path`` and call ``registry.refresh()`` to see the entry points.
    Returns ``root``."""
    folder = root / package
    folder.mkdir()
    (folder / "__init__.py").write_text("")
    for name, source in modules.items():
        (folder / f"{name}.py").write_text(source)
    dist_info = root / f"{package}-{version}.dist-info"
    dist_info.mkdir()
    distribution = package.replace("_", "-")
    (dist_info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {distribution}\nVersion: {version}\n")
    sections = [
        f"[{group}]\n" + "".join(f"{name} = {target}\n" for name, target in points.items())
        for group, points in entry_points.items()
    ]
    (dist_info / "entry_points.txt").write_text("\n".join(sections))
    return root
