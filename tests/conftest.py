"""Shared fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def repo() -> Path:
    return REPO


@pytest.fixture
def repo_cwd(monkeypatch):
    """Run in the repository root: robot YAMLs with relative model paths
    (ergoCub) resolve against the working directory."""
    monkeypatch.chdir(REPO)


SHARED_ERGOCUB = REPO.parent / "shared" / "robots" / "ergocub" / "ergocub.xml"


def shared_robot(name: str):
    """``name`` as a pytest param, skipped when its model lives under
    ``../shared`` and is absent (the suite must run from pip packages alone)."""
    missing = name == "ergocub" and not SHARED_ERGOCUB.is_file()
    return pytest.param(name, marks=pytest.mark.skipif(missing, reason=f"{SHARED_ERGOCUB} is absent"))
