"""`layered-locomotion experiment humanoid`: its cases, results.json on a very
short run, bad input; the growing payload of the scenario layer."""

from __future__ import annotations

import json
import subprocess

import mujoco
import numpy as np
import pytest

from layered_locomotion.cli import main
from layered_locomotion.config.scenario import PayloadConfig
from layered_locomotion.config.stack import load_config
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.experiments import humanoid
from layered_locomotion.scheduler import build_stack
from layered_locomotion.testing.models import robot_available

needs_g1 = pytest.mark.skipif(not robot_available("g1"), reason="g1 model absent")


# ------------------------------------------------------------------ growing payload


def test_payload_growth_is_linear_over_its_window_and_validated():
    payload = PayloadConfig(mass=1.0, growth={"final_mass": 6.0, "start_s": 2.0, "duration_s": 4.0})
    assert [payload.mass_at(t) for t in (0.0, 2.0, 3.0, 6.0, 9.0)] == pytest.approx([1.0, 1.0, 2.25, 6.0, 6.0])
    assert payload.max_mass == 6.0
    constant = PayloadConfig(mass=3.0)
    assert constant.mass_at(5.0) == 3.0 and constant.max_mass == 3.0
    with pytest.raises(ValueError, match="must exceed the payload's mass"):
        PayloadConfig(mass=6.0, growth={"final_mass": 6.0})
    with pytest.raises(ValueError, match="duration_s"):
        PayloadConfig(mass=1.0, growth={"final_mass": 2.0, "duration_s": 0.0})


@needs_g1
@pytest.mark.usefixtures("repo_cwd")
def test_growing_payload_gains_its_mass_in_mujoco_and_loads_the_feet():
    box = "mass: 1.0, body: torso_link, offset: [0.2, 0, -0.066], size: 0.1"

    def standing(payload: str):
        config = load_config("configs/g1_stand.yaml",
                             overrides=["schedule.duration_s=1.4", f"scenario.payload={{{payload}}}"])
        stack = build_stack(config)
        return stack, stack.run()

    stack, grown = standing(box + ", growth: {final_mass: 5.0, start_s: 0.1, duration_s: 0.2}")
    sim = stack.sim
    body = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "payload")
    assert grown.completed and not grown.fell
    assert sim.payload_mass() == pytest.approx(5.0) and sim.model.body_mass[body] == pytest.approx(5.0)
    _, constant = standing(box)
    assert float(sim.model.body_subtreemass[0]) == pytest.approx(float(_.sim.model.body_subtreemass[0]) + 4.0)

    def feet_load(result) -> float:  # mean vertical ground force once the robot settled [N]
        log = result.log
        total = sum(log[key][:, 2] for key in log if key.startswith("force/"))
        return float(np.mean(total[log["time"] > 1.2]))

    assert feet_load(grown) - feet_load(constant) == pytest.approx(4.0 * 9.81, abs=4.0)  # the 4 kg gained


# ------------------------------------------------------------------ cases


@needs_g1
@pytest.mark.usefixtures("repo_cwd")
def test_cases_cover_the_three_scenarios_for_each_variant():
    cases = humanoid.make_cases("g1")
    assert [c.name for c in cases] == [
        "box_speeds_fast_nominal", "box_speeds_fast_stable", "box_speeds_slow_nominal", "box_speeds_slow_stable",
        "growing_payload_nominal", "growing_payload_stable", "pushes_nominal", "pushes_stable",
    ]
    by_name = {c.name: c for c in cases}
    base = load_config("configs/g1_walk.yaml")
    assert by_name["box_speeds_fast_stable"].speed == base.planner.forward_speed
    assert by_name["box_speeds_slow_stable"].speed == pytest.approx(0.7 * base.planner.forward_speed)
    for case in cases:
        assert case.config["mpc"]["kind"] == case.variant
        config = humanoid.config_from_dict(dict(case.config))
        if case.scenario == "box_speeds":  # the config's box, no push
            assert config.scenario.pushes == [] and config.scenario.payload.mass == base.scenario.payload.mass
        elif case.scenario == "growing_payload":  # grows to 6 kg, then the config's push
            payload = config.scenario.payload
            assert payload.mass_at(0.0) < payload.mass_at(5.0) < payload.max_mass == 6.0
            assert humanoid.push_newton_max(config) == pytest.approx(80.0)
            assert config.scenario.pushes[0].start_s > payload.growth.start_s + payload.growth.duration_s
        else:  # lateral 60, 80, 100 N, no box
            assert config.scenario.payload is None
            forces = np.array([push.force for push in config.scenario.pushes])
            assert np.linalg.norm(forces, axis=1) == pytest.approx([60.0, 80.0, 100.0])
            assert np.all(forces[:, [0, 2]] == 0.0)  # sideways
    stable = humanoid.make_cases("g1", variants=["stable"], scenarios=["pushes", "box_speeds"],
                                 overrides={"stable": ["mpc.horizon_knots=8", "planner.forward_speed=0.1"]})
    assert [c.name for c in stable] == ["pushes_stable", "box_speeds_fast_stable", "box_speeds_slow_stable"]
    assert all(c.config["mpc"]["horizon_knots"] == 8 for c in stable)
    assert [c.speed for c in stable] == pytest.approx([0.1, 0.1, 0.07])  # the scenarios start from the overridden walk


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--robot", "atlas"], "unknown robot 'atlas'; robots are ['ergocub', 'g1']"),
        (["--robot", "g1", "--variants", "nominal,robust"], "unknown humanoid variants ['robust']"),
        (["--robot", "g1", "--scenarios", "stairs"], "unknown humanoid scenarios ['stairs']"),
        (["--robot", "g1", "--trials", "3"], "--trials: not an option of `experiment humanoid`"),
        (["--robot", "g1", "--set", "mpc.kind=robust"], "unknown mpc kind 'robust'"),
        (["--robot", "g1", "--set", "scenario.pushes=[]"], "its first scenario.pushes entry; it has not both"),
        (["--robot", "g1", "--set-stable", "mpc.horizon_knots=-1"], "mpc.horizon_knots"),
    ],
)
@pytest.mark.usefixtures("repo_cwd")
def test_bad_input_is_a_clear_error_with_exit_code_2(arguments, message, tmp_path, capsys):
    if "g1" in arguments and not robot_available("g1"):
        pytest.skip("g1 model absent")
    code = main(["experiment", "humanoid", "--out", str(tmp_path / "out"), "--allow-dirty", *arguments])
    error = capsys.readouterr().err
    assert code == 2
    assert message in error and "Traceback" not in error
    assert not (tmp_path / "out" / "results.json").exists()


def test_missing_ergocub_files_are_named(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # ergoCub's model path is relative to the working directory
    code = main(["experiment", "humanoid", "--out", str(tmp_path / "out"), "--robot", "ergocub", "--allow-dirty"])
    error = capsys.readouterr().err
    assert code == 2 and "the ergocub model files were not found" in error and "Traceback" not in error


def test_humanoid_options_are_refused_by_the_other_experiments(tmp_path, capsys):
    assert main(["experiment", "fig1", "--out", str(tmp_path), "--robot", "g1"]) == 2
    assert "--robot: only for `experiment table1` or `experiment humanoid`" in capsys.readouterr().err
    assert main(["experiment", "table1", "--out", str(tmp_path), "--scenarios", "pushes"]) == 2
    assert "--scenarios: only for `experiment humanoid`" in capsys.readouterr().err


@needs_g1
@pytest.mark.usefixtures("repo_cwd")
def test_a_dirty_checkout_is_refused_before_any_run(tmp_path):
    source = tmp_path / "checkout"
    source.mkdir()
    git = ["git", "-C", str(source), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(["git", "init", "-q", str(source)], check=True)
    (source / "tracked.py").write_text("")
    subprocess.run([*git, "add", "tracked.py"], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "one"], check=True)
    (source / "untracked.py").write_text("")
    with pytest.raises(ConfigError, match="uncommitted changes"):
        humanoid.run_humanoid(tmp_path / "out", robot="g1", source=source)
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ a very short run


@needs_g1
@pytest.mark.usefixtures("repo_cwd")
def test_results_json_of_a_short_g1_case(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["experiment", "humanoid", "--robot", "g1", "--out", str(out), "--variants", "stable",
                 "--scenarios", "growing_payload", "--workers", "1", "--allow-dirty",
                 "--set-stable", "schedule.duration_s=1.2", "--set-stable", "planner.start_time=0.3",
                 "--set-stable", "planner.shift_s=0.2"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "growing_payload_stable" in captured.out and "[humanoid] 1/1 done: growing_payload_stable" in captured.err
    results = json.loads((out / "results.json").read_text())
    assert results["robot"] == "g1"
    assert {"commit", "dirty", "allow_dirty", "mujoco"} <= set(results["provenance"])
    assert results["provenance"]["allow_dirty"] is True
    (row,) = results["cases"]
    assert {"scenario", "speed", "variant", "robot", "success", "steps_completed", "foothold_error_max_m",
            "angular_momentum_per_mass_max", "payload_kg_max", "push_newton_max", "mpc_constraints"} <= set(row)
    assert (row["scenario"], row["variant"], row["robot"], row["speed"]) == ("growing_payload", "stable", "g1", 0.2)
    assert row["payload_kg_max"] == 6.0 and row["push_newton_max"] == 80.0
    assert {"converged_fraction", "lyapunov_satisfied_fraction"} <= set(row["mpc_constraints"])
    summary = json.loads((out / "growing_payload_stable" / "summary.json").read_text())
    assert row["steps_completed"] == summary["walking"]["steps_completed"] >= 1  # the first step landed
    assert row["success"] is False  # 12 steps planned, 1.2 s run: not all landed
    assert row["fell"] is False and 0.0 < row["angular_momentum_per_mass_max"] < 0.3
    assert "growing_payload_stable" in (out / "table.txt").read_text()
    for name in ("com.png", "footholds.png", "stability.png", "config.yaml"):
        assert (out / "growing_payload_stable" / name).is_file(), name


def test_footholds_match_the_walking_summary():
    from layered_locomotion.planning.walk_metrics import walking_summary
    from layered_locomotion.planning.walk_pattern import PlannedStep

    time = np.arange(0.0, 2.0, 0.01)
    steps = [PlannedStep("left", 0.2, 0.6, np.zeros(3), np.array([0.3, 0.1, 0.0]), 0.0),
             PlannedStep("right", 0.8, 1.2, np.zeros(3), np.array([0.6, -0.1, 0.0]), 0.0),
             PlannedStep("left", 1.4, 1.95, np.zeros(3), np.array([0.9, 0.1, 0.0]), 0.0)]  # lands after the run
    log = {
        "time": time, "com": np.zeros((time.size, 3)), "com_reference": np.zeros((time.size, 3)),
        "angular_momentum": np.zeros((time.size, 3)),
        "contact/left": np.tile([0.32, 0.1, 0.0], (time.size, 1)), "active/left": np.ones(time.size, bool),
        "contact/right": np.tile([0.6, -0.06, 0.0], (time.size, 1)), "active/right": np.ones(time.size, bool),
    }
    feet = humanoid.footholds(log, steps)
    assert feet.errors[:2] == pytest.approx([0.02, 0.04]) and np.isnan(feet.errors[2])
    summary = walking_summary(log, steps, mass=1.0)
    assert summary.foothold_error_max_m == pytest.approx(np.nanmax(feet.errors))
    assert summary.steps_completed == int(np.sum(np.isfinite(feet.errors)))
