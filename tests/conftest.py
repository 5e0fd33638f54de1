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

