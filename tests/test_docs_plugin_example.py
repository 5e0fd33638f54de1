"""The outside MPC plugin of docs/plugins.md, installed with pip and run.

The code blocks of docs/plugins.md whose first line is ``# file: PATH`` are
the plugin package; they are written into a temporary folder, installed with
``pip install --target`` (a real wheel build: its entry point comes from the
documented pyproject.toml) and run in subprocesses that see the target
folder through PYTHONPATH only.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "plugins.md"
BLOCK = re.compile(r"^```[a-z]*\n# file: (?P<path>\S+)\n(?P<body>.*?)^```$", re.DOTALL | re.MULTILINE)
EXPECTED_FILES = {
    "pyproject.toml",
    "src/com_floor_mpc/__init__.py",
    "src/com_floor_mpc/config.py",
    "src/com_floor_mpc/controller.py",
    "compare.py",
    "tests/test_com_floor.py",
}


def documented_files() -> dict[str, str]:
    """``# file:`` blocks of docs/plugins.md: path -> content (marker line kept:
    a comment in TOML and Python alike)."""
    files: dict[str, str] = {}
    for match in BLOCK.finditer(DOC.read_text()):
        path = match["path"]
        assert path not in files, f"{path} is given twice in {DOC.name}"
        files[path] = f"# file: {path}\n{match['body']}"
    return files


def documented_output() -> list[str]:
    """The output of ``compare.py`` as the doc shows it: the first block without
    a language after the ``compare.py`` block."""
    text = DOC.read_text()
    compare = next(match for match in BLOCK.finditer(text) if match["path"] == "compare.py")
    blocks = re.finditer(r"^```(?P<language>[a-z]*)\n(?P<body>.*?)^```$", text[compare.end():], re.DOTALL | re.MULTILINE)
    output = next((block["body"] for block in blocks if not block["language"]), None)
    assert output is not None, "no output block after compare.py"
    return output.splitlines()


def test_the_doc_gives_the_whole_package():
    assert set(documented_files()) == EXPECTED_FILES


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """The package written from the doc and pip-installed into ``<tmp>/site``;
    returns (package folder, subprocess environment)."""
    root = tmp_path_factory.mktemp("docs_plugin")
    package = root / "com-floor-mpc"
    for path, text in documented_files().items():
        target = package / path
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text)
    site = root / "site"
    command = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(site), str(package)]
    # Offline when the build backend is at hand; else pip builds it in an isolated
    # environment from the package index, as any pip install of a plugin does.
    if all(importlib.util.find_spec(name) for name in ("setuptools", "wheel")):
        command.insert(4, "--no-build-isolation")
    build = subprocess.run(command, check=False, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    entry_points = next(site.glob("com_floor_mpc-*.dist-info")) / "entry_points.txt"
    assert "com_floor = com_floor_mpc.config:ComFloorMpcConfig" in entry_points.read_text()
    env = {**os.environ, "PYTHONPATH": str(site)}
    return package, env


def run(arguments: list[str], *, cwd: Path, env: dict[str, str]) -> str:
    done = subprocess.run([sys.executable, *arguments], check=False, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def test_the_entry_point_is_found(installed):
    package, env = installed
    listing = json.loads(run(["-m", "layered_locomotion.cli", "plugins", "--json"], cwd=package, env=env))
    assert {"com_floor", "nominal", "stable"} <= set(listing["mpc"])


def test_the_extension_changes_the_closed_loop(installed):
    package, env = installed
    lines = run(["compare.py"], cwd=package, env=env).splitlines()
    assert lines == documented_output()
    runs = {}
    for line in lines:
        kind, rest = line.split(": ", 1)
        fields = dict(re.findall(r"(\w+)=(\[[^\]]*\]|\S+)", rest))
        runs[kind] = fields
    assert set(runs) == {"nominal", "com_floor"}
    assert runs["nominal"]["success"] == runs["com_floor"]["success"] == "True"
    # The nominal MPC holds the 0.53 m reference; the floor lifts the CoM to 0.56 m.
    assert abs(float(runs["nominal"]["final_com_z"]) - 0.53) < 2e-3
    assert abs(float(runs["com_floor"]["final_com_z"]) - 0.56) < 2e-3
    # The run's per-solve log has the extension's constraint family and diagnostics.
    assert runs["nominal"]["floor_columns"] == "[]"
    assert "'violation/com_floor'" in runs["com_floor"]["floor_columns"]
    assert "'com_floor_margin_end'" in runs["com_floor"]["floor_columns"]


def test_the_plugins_own_test_passes(installed):
    package, env = installed
    out = run(["-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_com_floor.py"], cwd=package, env=env)
    assert "1 passed" in out
