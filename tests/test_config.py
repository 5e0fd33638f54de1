"""Config: YAML round trip, unknown keys and kinds, every shipped YAML valid."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from layered_locomotion.config import dump_config, load_config
from layered_locomotion.config.stack import config_from_dict, with_kind
from layered_locomotion.exceptions import ConfigError, PluginError
from layered_locomotion.registry import config_class, installed_kinds

REPO = Path(__file__).resolve().parent.parent
STACK_CONFIGS = sorted(p for p in (REPO / "configs").glob("*.yaml"))


def minimal() -> dict:
    return {
        "planner": {"kind": "footsteps"},
        "mpc": {"kind": "stable", "horizon_knots": 8},
        "wbc": {"kind": "passthrough"},
        "sim": {"kind": "centroidal"},
    }


def test_round_trip_keeps_kind_and_values(tmp_path):
    config = config_from_dict(minimal())
    text = dump_config(config)
    data = yaml.safe_load(text)
    for layer in ("planner", "mpc", "wbc", "sim"):
        assert "kind" in data[layer]
    assert data["mpc"]["kind"] == "stable" and data["mpc"]["k1"] == [0.1, 0.1, 0.1]
    path = tmp_path / "stack.yaml"
    path.write_text(text)
    again = load_config(path)
    assert again == config
    assert dump_config(again) == text


def test_unknown_key_rejected_with_its_path():
    data = minimal()
    data["mpc"]["horizon_knotz"] = 3
    with pytest.raises(ConfigError) as error:
        config_from_dict(data)
    assert error.value.path == "mpc.horizon_knotz"
    assert "mpc.horizon_knotz" in str(error.value)


def test_nested_unknown_key_path():
    data = minimal()
    data["schedule"] = {"rates": {"mpcc": 10}}
    with pytest.raises(ConfigError, match=r"schedule\.rates\.mpcc"):
        config_from_dict(data)


def test_bad_value_names_the_field():
    data = minimal()
    data["mpc"]["knot_dt"] = -0.1
    with pytest.raises(ConfigError, match=r"mpc\.knot_dt"):
        config_from_dict(data)


def test_unknown_kind_lists_installed_kinds():
    data = minimal()
    data["mpc"]["kind"] = "magic"
    with pytest.raises(ConfigError) as error:
        config_from_dict(data)
    message = str(error.value)
    assert "magic" in message and "nominal" in message and "stable" in message
    with pytest.raises(PluginError, match="installed kinds: .*nominal"):
        config_class("mpc", "magic")


def test_builtins_registered_through_entry_points():
    assert {"nominal", "stable"} <= set(installed_kinds("mpc"))
    assert "footsteps" in installed_kinds("planner")
    assert "centroidal" in installed_kinds("sim")
    assert "passthrough" in installed_kinds("wbc")


def test_reading_configs_does_not_import_casadi():
    code = (
        "import sys; from layered_locomotion.config.stack import config_from_dict;"
        "config_from_dict({'planner': {'kind': 'footsteps'}, 'mpc': {'kind': 'stable'},"
        "'wbc': {'kind': 'passthrough'}, 'sim': {'kind': 'centroidal'}});"
        "print('casadi' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_override_and_yaml_errors(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("mpc: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(path)
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "missing.yaml")
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump(minimal()))
    assert load_config(good, overrides=["mpc.horizon_knots=5"]).mpc.horizon_knots == 5
    with pytest.raises(ConfigError, match="dotted.key=value"):
        load_config(good, overrides=["mpc.horizon_knots"])


@pytest.mark.parametrize("path", STACK_CONFIGS, ids=lambda p: p.name)
def test_every_shipped_config_validates(path, monkeypatch):
    from layered_locomotion.config.checks import check_config

    from layered_locomotion.testing.models import robot_available

    monkeypatch.chdir(REPO)  # ergoCub's model path is relative to the repository
    config = load_config(path)
    if config.robot.kind == "model" and not robot_available(config.robot.name):
        pytest.skip(f"{config.robot.name} model absent")  # e.g. ergoCub without ../shared
    check_config(config)  # the robot loads, the scenario's bodies exist, the simulator applies it
    assert config.name


def test_cli_validate_exit_codes(tmp_path):
    assert STACK_CONFIGS
    ok = subprocess.run(
        [sys.executable, "-m", "layered_locomotion.cli", "validate", str(STACK_CONFIGS[0])],
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0, ok.stderr
    data = yaml.safe_load(STACK_CONFIGS[0].read_text())
    data["sim"]["bogus_option"] = 1
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    out = subprocess.run(
        [sys.executable, "-m", "layered_locomotion.cli", "validate", str(bad)], capture_output=True, text=True
    )
    assert out.returncode != 0
    assert "sim.bogus_option" in out.stderr


def test_swapping_a_layers_kind_drops_the_files_options_of_the_old_kind():
    from layered_locomotion.config.stack import KindSwapWarning

    with pytest.warns(KindSwapWarning, match="adaptation_gain, mpc.soft_constraints"):
        config = load_config(REPO / "configs/aliengo_trot.yaml", overrides=["mpc.kind=nominal"])
    assert config.mpc.kind == "nominal" and config.mpc.k1 == (1.0, 1.0, 10.0)  # shared options stay
    # An option given on the command line is never dropped: it is an error for the new kind.
    with pytest.raises(ConfigError, match="adaptation_gain"):
        load_config(REPO / "configs/aliengo_trot.yaml", overrides=["mpc.kind=nominal", "mpc.adaptation_gain=3"])
    # Without a swap, nothing is dropped.
    assert load_config(REPO / "configs/aliengo_trot.yaml").mpc.adaptation_gain == 10.0


def test_with_kind_keeps_only_the_new_kinds_options():
    stable = {"kind": "stable", "soft_constraints": False, "adaptation_gain": 10.0, "formulation": "condensed",
              "sqp": {"qp_solver": "active_set"}}
    nominal = with_kind(stable, layer="mpc", kind="nominal")
    assert nominal == {"kind": "nominal", "formulation": "condensed", "sqp": {"qp_solver": "active_set"}}
    assert stable["kind"] == "stable" and "soft_constraints" in stable  # the input is not changed
    config_class("mpc", "nominal").model_validate(nominal)
    with pytest.raises(PluginError, match="no_such_mpc"):
        with_kind(stable, layer="mpc", kind="no_such_mpc")
