"""Fuzzing the validate path: 1000 generated ``--set`` strings, configs and file
contents each end in a valid config or a clean one-line error (exit 2), never
anything else."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from layered_locomotion.cli import main

REPO = Path(__file__).resolve().parent.parent
BASES = [REPO / "configs" / "aliengo_trot_flat.yaml", REPO / "configs" / "fig1_stable.yaml"]

pytestmark = pytest.mark.usefixtures("repo_cwd")

# Derandomized, without an example database: every run tries the same examples.
def fuzz(examples: int) -> settings:
    return settings(max_examples=examples, deadline=None, derandomize=True, database=None,
                    suppress_health_check=list(HealthCheck))


def dotted_paths(node, prefix=()) -> list[str]:
    """Every key path of a nested mapping/list, e.g. ``mpc.weights.com.2``."""
    paths = [".".join(prefix)] if prefix else []
    if isinstance(node, dict):
        for key, value in node.items():
            paths += dotted_paths(value, (*prefix, str(key)))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            paths += dotted_paths(value, (*prefix, str(index)))
    return paths


def _dumped(path: Path) -> dict:
    from layered_locomotion.config import dump_config, load_config

    return yaml.safe_load(dump_config(load_config(path)))


KNOWN_PATHS = sorted({p for base in BASES for p in dotted_paths(_dumped(base))} | {
    "scenario.pushes", "scenario.payload", "scenario.faults", "scenario.ground.friction", "schedule.periods.mpc",
    "robot.name", "scenario.payload.body", "scenario.faults.measurement_noise.com_position",
})

numbers = st.one_of(
    st.integers(min_value=-10**6, max_value=10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 0.15, 1e-300, 1e300, math.nan, math.inf]),
)
leaves = st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=12), st.sampled_from(["base", "nobody", "stable", "mujoco", "flat"]))
values = st.recursive(leaves, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4), max_leaves=12)

key_text = st.one_of(
    st.sampled_from(KNOWN_PATHS),
    st.builds(lambda a, b: f"{a}.{b}", st.sampled_from(KNOWN_PATHS), st.text(max_size=6)),
    st.builds(lambda a: a.replace(".", "..", 1), st.sampled_from(KNOWN_PATHS)),
    st.text(max_size=20),
)
yaml_text = st.one_of(
    values.map(lambda v: yaml.safe_dump(v, default_flow_style=True).strip()),
    st.text(alphabet="[]{},:-'\"!&*#|>%@` .nanif0123456789e+", max_size=16),
    st.text(max_size=16),
)
set_strings = st.one_of(st.builds(lambda k, v: f"{k}={v}", key_text, yaml_text), st.text(max_size=30))


def validate(capsys, *argv: str) -> None:
    code = main(["validate", *argv])
    out, err = capsys.readouterr()
    assert code in (0, 2), err  # 3 is an unexpected exception (a traceback)
    event("valid" if code == 0 else "refused")  # --hypothesis-show-statistics shows the mix
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), err
    else:
        assert "valid" in out


@fuzz(500)
@given(base=st.sampled_from(BASES), assignments=st.lists(set_strings, min_size=1, max_size=3))
def test_fuzzed_set_strings(capsys, base, assignments):
    validate(capsys, str(base), *[f"--set={text}" for text in assignments])


def plant(config: dict, path: list[str], value, *, rename: str | None) -> None:
    """Put ``value`` at ``path`` (under the key ``rename`` instead, if given),
    creating mappings on the way; paths through other kinds of nodes are skipped."""
    node = config
    for part in path[:-1]:
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                return
            node = node[int(part)]
        elif isinstance(node, dict):
            node = node.setdefault(part, {})
        else:
            return
    last = path[-1]
    if isinstance(node, list) and last.isdigit() and int(last) < len(node):
        node[int(last)] = value
    elif isinstance(node, dict):
        node[rename or last] = value


@fuzz(250)
@given(base=st.sampled_from(BASES), data=st.data())
def test_fuzzed_configs(capsys, tmp_path_factory, base, data):
    # A shipped config with random subtrees replaced (or keys added) by random values.
    config = _dumped(base)
    for _ in range(data.draw(st.integers(1, 3))):
        plant(config, data.draw(st.sampled_from(KNOWN_PATHS)).split("."), data.draw(values),
              rename=data.draw(st.one_of(st.none(), st.text(min_size=1, max_size=8))))
    file = tmp_path_factory.mktemp("fuzz") / "stack.yaml"
    file.write_text(yaml.safe_dump(config))
    validate(capsys, str(file))


@fuzz(250)
@given(content=st.one_of(st.binary(max_size=64), st.text(max_size=64).map(str.encode)))
def test_fuzzed_file_contents(capsys, tmp_path_factory, content):
    file = tmp_path_factory.mktemp("raw") / "stack.yaml"
    file.write_bytes(content)
    validate(capsys, str(file))
