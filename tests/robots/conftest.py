"""Make the source tree importable when the package is not installed."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]

if importlib.util.find_spec("layered_locomotion") is None:
    sys.path.insert(0, str(REPO_ROOT / "src"))
