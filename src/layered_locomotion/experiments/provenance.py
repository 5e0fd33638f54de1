"""Where a campaign's results come from: the code's commit, whether the tree
was clean, and the versions of what computed them."""

from __future__ import annotations

import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

from layered_locomotion.exceptions import ConfigError

PACKAGES = {"package_version": "layered-locomotion", "numpy": "numpy", "casadi": "casadi", "mujoco": "mujoco",
            "pinocchio": "pin"}


def source_root() -> Path:
    """The directory the package is imported from (a checkout's ``src/..``)."""
    return Path(__file__).resolve().parents[3]


def _git(root: Path, *arguments: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(root), *arguments], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def provenance(root: Path | None = None, *, allow_dirty: bool = False) -> dict[str, Any]:
    """``{commit, dirty, allow_dirty, package_version, python, numpy, casadi,
    mujoco, pinocchio}``.

    ``commit`` is None when the code is not a git checkout (an installed
    wheel: then ``package_version`` is what identifies it). A checkout with
    uncommitted changes to tracked files, or untracked files that are not
    ignored, is refused (:class:`ConfigError`) unless ``allow_dirty``: results
    must be rebuildable from a commit.
    """
    root = root if root is not None else source_root()
    commit = _git(root, "rev-parse", "HEAD")
    dirty = None
    if commit is not None:
        status = _git(root, "status", "--porcelain")
        dirty = bool(status)
        if dirty and not allow_dirty:
            first = status.splitlines()[0] if status else ""
            raise ConfigError(
                f"the code in {root} has uncommitted changes ({first.strip()!r}...): commit them, or pass "
                "--allow-dirty (recorded in campaign.json)", path="allow_dirty",
            )
    out: dict[str, Any] = {"commit": commit, "dirty": dirty, "allow_dirty": bool(allow_dirty),
                           "python": platform.python_version()}
    for key, distribution in PACKAGES.items():
        try:
            out[key] = metadata.version(distribution)
        except metadata.PackageNotFoundError:
            out[key] = None
    return out
