"""Bad input is refused up front, in one line, with exit 2 and the field's path;
faults in the world (NaN measurements, failing layers) are survived and counted."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from layered_locomotion.cli import main
from layered_locomotion.config import dump_config, load_config
from layered_locomotion.config.checks import check_config
from layered_locomotion.config.stack import config_from_dict
from layered_locomotion.exceptions import ConfigError

REPO = Path(__file__).resolve().parent.parent
TROT = str(REPO / "configs" / "aliengo_trot_flat.yaml")
FIG1 = str(REPO / "configs" / "fig1_stable.yaml")

pytestmark = pytest.mark.usefixtures("repo_cwd")


def cli_error(capsys, *argv: str) -> str:
    """Run the CLI; it must exit 2 with one line on stderr, and return that line."""
    code = main(list(argv))
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


@pytest.mark.parametrize(
    "override, expected",
    [
        ("scenario.payload={mass: .nan}", "scenario.payload.mass: must be a finite number"),
        ("planner.forward_speed=.nan", "planner.forward_speed: must be a finite number"),
        ("mpc.knot_dt=.inf", "mpc.knot_dt: must be a finite number"),
        ("scenario.com_force=[0, -.inf, 0]", "scenario.com_force.1: must be a finite number"),
        ("scenario.pushes=[{force: [1, .nan, 0], start_s: 1, duration_s: 0.1}]", "scenario.pushes.0.force.1: must be a finite"),
        ("scenario.pushes=[{force: [1, 0, 0], start_s: 1, duration_s: 0.1, body: nobody}]",
         "scenario.pushes.0.body: no body named 'nobody' in robot 'aliengo'"),
        ("scenario.payload={mass: 1, body: nobody}", "scenario.payload.body: no body named 'nobody'"),
        ("robot.name=nosuchrobot", "robot.name: unknown robot 'nosuchrobot'"),
        ("mpc.horizon_knots=[1,", "--set 'mpc.horizon_knots=[1,': the value is not valid YAML"),
        ("mpc..horizon_knots=5", "malformed key 'mpc..horizon_knots'"),
        ("mpc.horizon_knotz=5", "mpc.horizon_knotz: unknown key 'horizon_knotz' (did you mean 'horizon_knots'?) "
                                "(from --set 'mpc.horizon_knotz=5')"),
        ("robot.nam=x", "robot.nam: unknown key 'nam' (did you mean 'name'?)"),  # no union tag in the path
        ("scenario.pushes.2.force=[1, 2, 3]", "scenario.pushes is not a list (no item 2)"),
        ("schedule.rates=true", "schedule.rates: must be a mapping, got bool"),  # found by the fuzz test
    ],
)
def test_validate_refuses_bad_values_in_one_line(capsys, override, expected):
    line = cli_error(capsys, "validate", TROT, "--set", override)
    assert expected in line
    assert "(in " not in line  # blamed on --set, not the file


@pytest.mark.parametrize(
    "override, path",
    [
        ("scenario.payload={mass: 1}", "scenario.payload"),
        ("scenario.terrain={kind: slope}", "scenario.terrain"),
        ("scenario.ground.friction=0.2", "scenario.ground"),
        ("scenario.pushes=[{force: [1, 0, 0], start_s: 1, duration_s: 0.1, body: base}]", "scenario.pushes.0.body"),
    ],
)
def test_the_reduced_simulator_refuses_what_it_cannot_apply(capsys, override, path):
    assert cli_error(capsys, "validate", FIG1, "--set", override).startswith(f"error: {path}: ")


def test_bad_config_files(capsys, tmp_path):
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff")
    assert "is not UTF-8 text" in cli_error(capsys, "validate", str(binary))
    assert "is a directory" in cli_error(capsys, "validate", str(tmp_path))
    assert "does not exist" in cli_error(capsys, "validate", str(tmp_path / "missing.yaml"))
    broken = tmp_path / "broken.yaml"
    broken.write_text("planner: {kind: gait\nmpc: [")
    assert "is not valid YAML" in cli_error(capsys, "validate", str(broken))


def test_bad_out_directories(capsys, tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert "is a file, not a directory" in cli_error(capsys, "run", FIG1, "--out", str(a_file))
    assert "cannot write there" in cli_error(capsys, "run", FIG1, "--out", "/proc/layered_locomotion_out")


def test_several_problems_stay_on_one_line(capsys, tmp_path):
    path = tmp_path / "two.yaml"
    data = yaml.safe_load(open(FIG1))
    data["mpc"]["horizon_knotz"] = 1
    data["schedule"]["duration_s"] = float("nan")
    path.write_text(yaml.safe_dump(data))
    line = cli_error(capsys, "validate", str(path))
    assert "2 problems" in line and "mpc.horizon_knotz" in line and "schedule.duration_s" in line


def test_a_partial_mapping_merges_with_the_file():
    config = load_config(TROT, overrides=["schedule.rates={planner: 25, mpc: 25}"])
    assert [config.schedule.period_ticks(layer) for layer in ("planner", "mpc", "wbc", "sim")] == [40, 40, 5, 1]
    faults = load_config(TROT, overrides=["scenario.faults={mpc_failure_probability: 0.05}",
                                          "scenario.faults={measurement_noise: {com_position: 0.01}}",
                                          "scenario.faults.measurement_noise={joint_position: 0.02}"]).scenario.faults
    assert faults.mpc_failure_probability == 0.05
    assert (faults.measurement_noise.com_position, faults.measurement_noise.joint_position) == (0.01, 0.02)
    # A mapping of another kind replaces the old one (its options would not fit).
    terrain = load_config(TROT, overrides=["scenario.terrain={kind: slope, angle_deg: 5}"]).scenario.terrain
    assert terrain.kind == "slope" and terrain.angle_deg == 5


def test_an_mpc_every_0_15_s_as_a_period():
    config = load_config(FIG1, overrides=["schedule.periods={mpc: 0.15}", "schedule.rates.mpc=null"])
    assert config.schedule.period_ticks("mpc") == 150
    assert config.schedule.rate_hz("mpc") == pytest.approx(1000 / 150)
    again = config_from_dict(yaml.safe_load(dump_config(config)))
    assert again == config and again.schedule.period_ticks("mpc") == 150
    with pytest.raises(ConfigError, match="not both"):
        load_config(FIG1, overrides=["schedule.periods.mpc=0.15"])  # the file gives rates.mpc
    with pytest.raises(ConfigError, match=r"periods.mpc = 0.1505 s is not a whole number of base ticks at .* \(150.5 ticks\)"):
        load_config(FIG1, overrides=["schedule.periods.mpc=0.1505", "schedule.rates.mpc=null"])


def test_pushes_act_on_the_reduced_simulator():
    from layered_locomotion.messages import WbcCommand
    from layered_locomotion.scheduler import build_layer

    data = yaml.safe_load(open(FIG1))
    config = config_from_dict(data)
    pushed = config_from_dict({**data, "scenario": {"pushes": [{"force": [0.0, 30.0, 0.0], "start_s": 0.1, "duration_s": 0.2}]}})
    check_config(pushed)
    momenta = []
    for stack_config in (config, pushed):
        planner = build_layer(stack_config, "planner")
        sim = build_layer(stack_config, "sim")
        sim.reset(plan=planner.initial_plan())
        for tick in range(500):
            state = sim.step(WbcCommand(tick=tick), tick=tick, time=tick * 1e-3)
        momenta.append(state.centroidal.linear_momentum)
    # No contact forces: the only horizontal force is the push, so Δp = F Δt.
    assert momenta[0][1] == 0.0
    assert momenta[1][1] == pytest.approx(30.0 * 0.2, rel=1e-12)


def test_build_runs_the_same_checks(tmp_path):
    from layered_locomotion.scheduler import build_stack

    data = yaml.safe_load(open(TROT))
    data["scenario"] = {"payload": {"mass": 1.0, "body": "nobody"}}
    with pytest.raises(ConfigError) as error:
        build_stack(config_from_dict(data))
    assert error.value.path == "scenario.payload.body"


def test_video_to_an_unwritable_path_warns_up_front(capsys, monkeypatch):
    from layered_locomotion import cli

    def no_run(config):
        assert config.sim.video_path is None  # the warning came first, the video was dropped
        raise ConfigError("stopped before running")

    monkeypatch.setattr("layered_locomotion.scheduler.build_stack", no_run)
    code = cli.main(["run", TROT, "--video", "/proc/no/video.mp4", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert "warning: --video '/proc/no/video.mp4': cannot write there" in err and "running without video" in err


def test_nan_in_a_robot_description_is_refused(capsys, tmp_path):
    description = yaml.safe_load(open(REPO / "configs" / "robots" / "aliengo.yaml"))
    description["friction"] = float("nan")
    description["contacts"][0]["offset"] = [0.0, 0.0, float("inf")]
    description["torque_limits"] = float("inf")  # "no limit" stays allowed
    path = tmp_path / "aliengo_nan.yaml"
    path.write_text(yaml.safe_dump(description))
    line = cli_error(capsys, "validate", TROT, "--set", f"robot.name={path}")
    assert line.startswith("error: robot.name: invalid robot description")
    assert "contacts.0.offset.2: Input should be a finite number; friction: Input should be a finite number" in line


def test_a_parameter_without_value_names_itself():
    from layered_locomotion.centroidal.nlp import NlpBuilder
    from layered_locomotion.exceptions import PluginError

    builder = NlpBuilder()
    x = builder.variable("x", 2)
    floor = builder.parameter("floor", 2)
    builder.add_least_squares(x - floor, 1.0)
    builder.constrain(x, lower=-1.0, family="box")
    nlp = builder.build(solver="ipopt", options={"print_time": False, "ipopt.print_level": 0}, name="toy")
    with pytest.raises(PluginError, match=r"toy: parameters declared but given no value: \['floor'\]"):
        nlp.pack_parameters({})
    with pytest.raises(PluginError, match="'floor': expected shape"):
        nlp.pack_parameters({"floor": [1.0, 2.0, 3.0]})


def test_an_unconstrained_problem_builds_and_solves():
    import numpy as np

    from layered_locomotion.centroidal.nlp import NlpBuilder

    builder = NlpBuilder()
    x = builder.variable("x", 2)
    target = builder.parameter("target", 2)
    builder.add_least_squares(x - target, 1.0)
    nlp = builder.build(solver="ipopt", options={"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"},
                        name="free")
    result = nlp.solve({"target": [1.0, -2.0]}, initial_x=np.zeros(2))
    assert result.stats.success
    np.testing.assert_allclose(result.values["x"].ravel(), [1.0, -2.0], atol=1e-8)
