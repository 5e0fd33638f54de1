"""Table I campaign: trial sampling, the resumable store, executors, aggregation.

Everything but the last test uses a fake simulation (no MuJoCo); the last runs
one short real Aliengo trial through the default base config.
"""

from __future__ import annotations

import functools
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from layered_locomotion.exceptions import ConfigError
from layered_locomotion.experiments import table1
from layered_locomotion.experiments.campaign import CampaignError, TrialStore, campaign_lock
from layered_locomotion.experiments.executors import (
    ExecutorError,
    InProcessExecutor,
    LocalProcessExecutor,
    make_executor,
)
from layered_locomotion.scheduler import RunResult

REPO = Path(__file__).resolve().parent.parent
GRID = {"payloads": (0.0, 15.0), "terrains": ("flat", "stairs"), "variants": ("nominal", "stable")}


# ------------------------------------------------------------- fakes


def fake_simulate(config) -> RunResult:
    """A deterministic stand-in for a run: the CoM sags by 2 mm per payload kg
    (plus seed noise); the nominal MPC falls with 15 kg on even seeds."""
    payload = config.scenario.payload.mass if config.scenario.payload is not None else 0.0
    rng = np.random.default_rng(config.schedule.seed)
    fell = config.mpc.kind == "nominal" and payload >= 15 and config.schedule.seed % 2 == 0
    steps = 50 if fell else 100
    time_s = np.arange(steps) * 0.01
    reference = np.tile([0.0, 0.0, 0.32], (steps, 1))
    reference[:, 0] = config.planner.forward_speed * time_s
    com = reference + [0.0, 0.0, -0.002 * payload] + rng.normal(0.0, 1e-3, (steps, 3))
    reference[0] = np.nan  # no plan before the planner first runs
    return RunResult(
        success=not fell, completed=not fell, fell=fell, error=None, ticks_run=steps * 10,
        sim_time_s=steps * 0.01, wall_time_s=0.01, call_counts={"mpc": steps}, fallbacks={"mpc": 0, "wbc": 0},
        solve_times_s={"mpc": [1e-3]}, log={"time": time_s, "com": com, "com_reference": reference},
    )


fake_trial = functools.partial(table1.run_trial, simulate=fake_simulate)


def raising_trial(job):
    if job.spec.key == (0.0, "stairs", "stable", 0):
        raise ValueError("boom in the controller")
    return fake_trial(job)


def dying_trial(job):
    if job.spec.key == (15.0, "stairs", "stable", 1):
        os._exit(1)  # a worker process dies (segfault, OOM kill)
    return fake_trial(job)


class CountingTrial:
    """In-process fake that counts calls and can be told to 'crash' (Ctrl-C) at call k."""

    def __init__(self, interrupt_at: int | None = None) -> None:
        self.calls: list[tuple] = []
        self.interrupt_at = interrupt_at

    def __call__(self, job):
        if self.interrupt_at is not None and len(self.calls) + 1 == self.interrupt_at:
            raise KeyboardInterrupt
        self.calls.append(job.spec.key)
        return fake_trial(job)


@pytest.fixture
def base_config(tmp_path: Path) -> Path:
    path = tmp_path / "base.yaml"
    path.write_text((REPO / "configs" / "aliengo_trot_flat.yaml").read_text())
    return path


def campaign(out: Path, base: Path, **kwargs):
    # The code's own checkout may be dirty while developing: provenance is tested below on a repo of its own.
    options = dict(trials=2, seed=7, duration_s=2.0, base_config=base, workers=1, quiet=True, plots=False,
                   trial_function=fake_trial, allow_dirty=True, **GRID)
    options.update(kwargs)
    return table1.run_table1(out, **options)


def read_trials(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]


def without_timing(records: list[dict]) -> dict:
    return {
        table1.record_key(r): {k: v for k, v in r.items() if k not in table1.TIMING_FIELDS} for r in records
    }


# ------------------------------------------------------------- sampling


def test_seed_is_reproducible_and_independent_of_the_variant():
    specs = table1.make_specs(trials=3, seed=1, **GRID)
    assert specs == table1.make_specs(trials=3, seed=1, **GRID)
    by_key = {spec.key: spec.seed for spec in specs}
    for (payload, terrain, variant, index), seed in by_key.items():
        assert by_key[(payload, terrain, "nominal", index)] == seed
    distinct = {by_key[(p, t, "stable", i)] for p in GRID["payloads"] for t in GRID["terrains"] for i in range(3)}
    assert len(distinct) == 2 * 2 * 3
    assert table1.derive_seed(1, 15, "stairs", 2) == by_key[(15.0, "stairs", "stable", 2)]
    assert table1.derive_seed(2, 15, "stairs", 2) != table1.derive_seed(1, 15, "stairs", 2)
    assert table1.sample_trial(5) == table1.sample_trial(5)


# The protocol's ranges (Table I: uniform speed, yaw rate, stair rise and go), written out
# here rather than read from table1, so that a wrong constant there fails.
PROTOCOL_RANGES = {"forward_speed": (0.1, 0.3), "yaw_rate": (-0.2, 0.2), "rise": (0.05, 0.10), "go": (0.5, 1.0)}


def test_trial_configs_span_the_protocol_ranges(base_config):
    from layered_locomotion.config.stack import read_yaml

    settings = table1.CampaignSettings(read_yaml(base_config), str(base_config), 10.0, 0)
    specs = table1.make_specs(trials=200, seed=3, payloads=[0], terrains=["stairs"], variants=["stable"])
    configs = [table1.trial_config(table1.TrialJob(spec, settings))[0] for spec in specs]
    reached = {  # what the runs are given, not what was drawn
        "forward_speed": [c.planner.forward_speed for c in configs],
        "yaw_rate": [c.planner.yaw_rate for c in configs],
        "rise": [c.scenario.terrain.rise for c in configs],
        "go": [c.scenario.terrain.go for c in configs],
    }
    for name, (low, high) in PROTOCOL_RANGES.items():
        values, width = np.array(reached[name]), high - low
        assert low <= values.min() and values.max() <= high, name
        # Uniform over the whole range: both ends reached, centred (200 draws: σ of the mean 0.02 width).
        assert values.min() < low + 0.05 * width and values.max() > high - 0.05 * width, name
        assert np.mean(values) == pytest.approx((low + high) / 2, abs=0.08 * width), name
        assert len(set(values)) == len(values), name  # one draw per trial


# The pyramid's placement on the commanded path: tests/test_stairs.py.


def test_trial_config_applies_the_sample(base_config):
    from layered_locomotion.config.stack import read_yaml

    settings = table1.CampaignSettings(read_yaml(base_config), str(base_config), 2.0, 0, ("mpc.horizon_knots=8",))
    spec = table1.make_specs(trials=1, seed=0, payloads=[10], terrains=["stairs"], variants=["nominal"])[0]
    config, overrides, sampled = table1.trial_config(table1.TrialJob(spec, settings))
    sample = table1.sample_trial(spec.seed)
    assert config.mpc.kind == "nominal" and config.mpc.horizon_knots == 8
    assert config.planner.forward_speed == sample.forward_speed and config.planner.yaw_rate == sample.yaw_rate
    assert config.scenario.payload.mass == 10.0 and config.scenario.payload.body is None
    assert config.scenario.terrain.kind == "pyramid_stairs" and config.scenario.terrain.rise == sample.rise
    assert config.schedule.duration_s == sampled["duration_s"] > 2.0  # long enough to cross the pyramid
    flat = table1.make_specs(trials=1, seed=0, payloads=[0], terrains=["flat"], variants=["stable"])[0]
    config, _, sampled = table1.trial_config(table1.TrialJob(flat, settings))
    assert config.scenario.payload is None and config.scenario.terrain.kind == "flat"
    assert sampled["terrain_params"] == {"kind": "flat"}


def test_variant_overrides_reach_only_their_variant(tmp_path, base_config):
    from layered_locomotion.config.stack import read_yaml

    settings = table1.CampaignSettings(
        read_yaml(base_config), str(base_config), 2.0, 0,
        variant_overrides={"stable": ("mpc.k1=[1.0, 1.0, 10.0]",)},
    )
    stable, nominal = (
        table1.make_specs(trials=1, seed=0, payloads=[0], terrains=["flat"], variants=[variant])[0]
        for variant in ("stable", "nominal")
    )
    assert table1.trial_config(table1.TrialJob(stable, settings))[0].mpc.k1 == (1.0, 1.0, 10.0)
    # k1 is shared (the nominal logs V̇ with it): the override does not reach the nominal.
    assert table1.trial_config(table1.TrialJob(nominal, settings))[0].mpc.k1 == (0.1, 0.1, 0.1)
    assert settings.manifest()["variant_overrides"] == {"stable": ["mpc.k1=[1.0, 1.0, 10.0]"]}
    # Defaults: the stable MPC's quadruped gains unless other stable overrides are given.
    assert table1._variant_overrides(None) == table1.DEFAULT_VARIANT_OVERRIDES
    assert table1._variant_overrides({"stable": ("mpc.k2=[1,1,1]",), "nominal": ()})["stable"] == ("mpc.k2=[1,1,1]",)
    # A stable-only key given to every trial fails before any trial runs, naming the field.
    with pytest.raises(ConfigError, match="adaptation_gain"):
        campaign(tmp_path / "bad", base_config, overrides=("mpc.adaptation_gain=10.0",))


# ------------------------------------------------------------- store and resume


def test_records_are_appended_and_a_rerun_skips_them(tmp_path, base_config):
    out = tmp_path / "run"
    first = CountingTrial()
    campaign(out, base_config, trial_function=first)
    assert len(first.calls) == 2 * 2 * 2 * 2
    records = read_trials(out)
    assert len(records) == 16 and all(r["com_z_error"] is not None for r in records)
    assert json.loads((out / "campaign.json").read_text())["duration_s"] == 2.0

    again = CountingTrial()
    campaign(out, base_config, trial_function=again)
    assert again.calls == [] and len(read_trials(out)) == 16

    more = CountingTrial()  # more trials per cell: only the new indices run
    campaign(out, base_config, trial_function=more, trials=3)
    assert sorted(more.calls) == sorted(s.key for s in table1.make_specs(trials=3, seed=7, **GRID) if s.trial == 2)
    assert len(read_trials(out)) == 24


def test_a_crash_midway_keeps_finished_trials_and_a_rerun_completes_the_rest(tmp_path, base_config):
    out = tmp_path / "run"
    crashing = CountingTrial(interrupt_at=6)
    with pytest.raises(KeyboardInterrupt):
        campaign(out, base_config, trial_function=crashing)
    assert len(read_trials(out)) == 5
    finished = {table1.record_key(r) for r in read_trials(out)}

    rest = CountingTrial()
    campaign(out, base_config, trial_function=rest)
    assert len(rest.calls) == 16 - 5 and not finished & set(rest.calls)
    assert len(read_trials(out)) == 16


def test_a_killed_process_loses_only_running_trials(tmp_path, base_config):
    out = tmp_path / "run"
    script = textwrap.dedent(f"""
        import time, functools, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_campaign import fake_trial
        from layered_locomotion.experiments import table1

        def slow(job):
            time.sleep(0.15)
            return fake_trial(job)

        table1.run_table1({str(out)!r}, trials=2, seed=7, duration_s=2.0, base_config={str(base_config)!r},
                          workers=1, quiet=True, plots=False, trial_function=slow, allow_dirty=True,
                          payloads=(0.0, 15.0), terrains=("flat", "stairs"), variants=("nominal", "stable"))
    """)
    process = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            path = out / "trials.jsonl"
            if path.exists() and len(path.read_text().splitlines()) >= 3:
                break
            time.sleep(0.05)
        os.kill(process.pid, signal.SIGKILL)
    finally:
        process.wait(timeout=10)
    done = read_trials(out)
    assert 3 <= len(done) < 16
    rest = CountingTrial()
    campaign(out, base_config, trial_function=rest)
    assert len(rest.calls) == 16 - len(done)
    assert len(read_trials(out)) == 16


def test_torn_last_line_is_dropped(tmp_path):
    path = tmp_path / "trials.jsonl"
    good = {"payload_kg": 0.0, "terrain": "flat", "variant": "stable", "trial": 0}
    path.write_text(json.dumps(good) + "\n" + '{"payload_kg": 0.0, "terr')
    store = TrialStore(path, table1.record_key)
    assert list(store.load()) == [(0.0, "flat", "stable", 0)]
    assert path.read_text() == json.dumps(good) + "\n"
    path.write_text(json.dumps(good) + "\nnot json\n" + json.dumps(good) + "\n")
    with pytest.raises(CampaignError, match=":2"):
        store.load()


def test_mismatched_manifest_is_refused(tmp_path, base_config):
    out = tmp_path / "run"
    campaign(out, base_config, trials=1)
    with pytest.raises(ConfigError, match="duration_s"):
        campaign(out, base_config, trials=1, duration_s=3.0)
    with pytest.raises(ConfigError, match="seed"):
        campaign(out, base_config, trials=1, seed=8)
    with pytest.raises(ConfigError, match="overrides"):
        campaign(out, base_config, trials=1, overrides=("mpc.horizon_knots=8",))
    edited = tmp_path / "edited.yaml"
    edited.write_text(base_config.read_text().replace("duty_factor: 0.6", "duty_factor: 0.55"))
    with pytest.raises(ConfigError, match="base_config"):
        campaign(out, edited, trials=1)
    copy = tmp_path / "copy.yaml"  # same content elsewhere: the same campaign
    copy.write_text(base_config.read_text())
    campaign(out, copy, trials=1)

    orphan = tmp_path / "orphan"
    orphan.mkdir()
    (orphan / "trials.jsonl").write_text((out / "trials.jsonl").read_text())
    with pytest.raises(ConfigError, match="campaign.json"):
        campaign(orphan, base_config, trials=1)


def test_a_second_run_on_the_same_directory_is_refused(tmp_path):
    with campaign_lock(tmp_path):
        with pytest.raises(CampaignError, match="another campaign"):
            with campaign_lock(tmp_path):
                pass


# ------------------------------------------------------------- results


def test_results_aggregation_and_outputs(tmp_path, base_config, capsys):
    out = tmp_path / "run"
    cells = campaign(out, base_config, trials=4, quiet=False, plots=True)
    records = read_trials(out)
    assert json.loads((out / "results.json").read_text()) == cells
    assert [(c["terrain"], c["payload_kg"], c["variant"]) for c in cells][:2] == [
        ("flat", 0.0, "nominal"), ("flat", 0.0, "stable")]
    for cell in cells:
        key = (cell["payload_kg"], cell["terrain"], cell["variant"])
        mine = [r for r in records if table1.record_key(r)[:3] == key]
        ok = [r["com_z_error"] for r in mine if r["success"]]
        assert cell["trials"] == 4 and cell["success_rate"] == len(ok) / 4
        assert cell["com_z_error_mean"] == pytest.approx(np.mean(ok))
        assert cell["com_z_error_std"] == pytest.approx(np.std(ok))
    by_cell = {(c["terrain"], c["payload_kg"], c["variant"]): c for c in cells}
    nominal_15, stable_15 = by_cell[("flat", 15.0, "nominal")], by_cell[("flat", 15.0, "stable")]
    # The paper's figures are attached to their own cells.
    assert nominal_15["paper_success_rate"] == 0.64 and stable_15["paper_com_z_error_mean"] == 0.017
    assert (out / "table1_success.png").stat().st_size > 0 and (out / "table1_com_z_error.png").stat().st_size > 0
    printed = capsys.readouterr().out
    assert "Table I" in printed and "64/94" in printed and "stairs" in printed


def test_com_z_error_is_the_mean_absolute_height_error_where_a_plan_exists(base_config):
    """A hand-made log through the trial runner: the record holds mean |Δz| over
    the rows with a reference, ignoring x/y, the sign and the rows without a plan."""
    from layered_locomotion.config.stack import read_yaml

    reference = np.array([[np.nan] * 3, [0.0, 0.0, 0.30], [0.1, 0.0, 0.30], [0.2, 0.0, 0.31]])
    com = np.array([[0.0, 0.0, 0.90], [0.5, 0.2, 0.31], [0.1, -0.4, 0.27], [0.2, 0.0, 0.33]])  # Δz: +1, −3, +2 cm

    def simulate(config) -> RunResult:
        return RunResult(success=True, completed=True, fell=False, error=None, ticks_run=40, sim_time_s=0.04,
                         wall_time_s=0.01, call_counts={"mpc": 4}, fallbacks={"mpc": 0, "wbc": 0},
                         solve_times_s={"mpc": [1e-3]},
                         log={"time": np.arange(4) * 0.01, "com": com, "com_reference": reference})

    settings = table1.CampaignSettings(read_yaml(base_config), str(base_config), 2.0, 0)
    spec = table1.make_specs(trials=1, seed=0, payloads=[0], terrains=["flat"], variants=["stable"])[0]
    record = table1.run_trial(table1.TrialJob(spec, settings), simulate=simulate)
    assert record["com_z_error"] == pytest.approx(0.02, abs=1e-12)
    assert record["com_z_error_max"] == pytest.approx(0.03, abs=1e-12)
    assert record["com_z_error_square_mean"] == pytest.approx((1 + 9 + 4) / 3 * 1e-4, abs=1e-15)
    assert record["com_z_error_samples"] == 3
    (cell,) = table1.aggregate([record], payloads=[0], terrains=["flat"], variants=["stable"])
    assert cell["com_z_error_mean"] == pytest.approx(0.02, abs=1e-12) and cell["success_rate"] == 1.0


def test_aggregate_uses_successful_trials_only():
    def record(variant, success, error):
        return {"payload_kg": 10.0, "terrain": "flat", "variant": variant, "trial": 0, "success": success,
                "com_z_error": error}

    records = [record("stable", True, 0.01), record("stable", True, 0.03), record("stable", False, 0.5),
               record("nominal", False, 0.2)]
    stable, nominal = table1.aggregate(records, payloads=[10], terrains=["flat"], variants=["stable", "nominal"])
    assert stable["trials"] == 3 and stable["success_rate"] == pytest.approx(2 / 3)
    assert stable["com_z_error_mean"] == pytest.approx(0.02) and stable["com_z_error_std"] == pytest.approx(0.01)
    assert nominal["success_rate"] == 0.0 and nominal["com_z_error_mean"] is None
    assert "—" in table1.format_table1([stable, nominal], variants=["stable", "nominal"])


@pytest.mark.parametrize("workers", [1, 2])
def test_a_trial_exception_is_recorded_as_a_failure(tmp_path, base_config, workers):
    out = tmp_path / "run"
    cells = campaign(out, base_config, trials=1, trial_function=raising_trial, workers=workers)
    records = read_trials(out)
    assert len(records) == 8
    (failed,) = [r for r in records if r["exception"]]
    assert failed["terrain"] == "stairs" and failed["variant"] == "stable" and failed["success"] is False
    assert "ValueError: boom in the controller" in failed["exception"]
    assert failed["command"]["forward_speed"] == table1.sample_trial(failed["seed"]).forward_speed
    cell = next(c for c in cells if c["terrain"] == "stairs" and c["variant"] == "stable" and c["payload_kg"] == 0)
    assert cell["success_rate"] == 0.0 and cell["exceptions"] == 1


# ------------------------------------------------------------- executors


def test_process_pool_gives_the_in_process_results(tmp_path, base_config):
    campaign(tmp_path / "serial", base_config)
    campaign(tmp_path / "pool", base_config, workers=2)
    assert without_timing(read_trials(tmp_path / "serial")) == without_timing(read_trials(tmp_path / "pool"))


def test_dask_executor_gives_the_local_results(tmp_path, base_config):
    pytest.importorskip("distributed")
    from layered_locomotion.experiments.executors import DaskExecutor

    campaign(tmp_path / "local", base_config, trials=1)
    executor = DaskExecutor(workers=1, processes=False)
    campaign(tmp_path / "dask", base_config, trials=1, executor=executor, trial_function=raising_trial)
    local = without_timing(read_trials(tmp_path / "local"))
    remote = without_timing(read_trials(tmp_path / "dask"))
    failed = [key for key, record in remote.items() if record["exception"]]
    assert failed == [(0.0, "stairs", "stable", 0)] and "boom" in remote[failed[0]]["exception"]
    assert {k: v for k, v in remote.items() if k not in failed} == {k: v for k, v in local.items() if k not in failed}


def test_a_dead_worker_stops_the_campaign_and_a_rerun_resumes(tmp_path, base_config):
    out = tmp_path / "run"
    with pytest.raises(ExecutorError, match="worker process died"):
        campaign(out, base_config, workers=2, trial_function=dying_trial)
    done = read_trials(out)
    assert len(done) < 16 and (15.0, "stairs", "stable", 1) not in {table1.record_key(r) for r in done}
    rest = CountingTrial()
    campaign(out, base_config, trial_function=rest)
    assert len(rest.calls) == 16 - len(done)


def test_dask_executor_without_dask_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails as if not installed
    with pytest.raises(ConfigError, match=r"layered-locomotion\[dask\]"):
        make_executor("dask", workers=1)


def test_executor_factory():
    assert isinstance(make_executor("local", workers=1), InProcessExecutor)
    pool = make_executor("local", workers=2)
    assert isinstance(pool, LocalProcessExecutor)
    pool.close()
    with pytest.raises(ConfigError, match="unknown executor"):
        make_executor("ray", workers=2)
    with pytest.raises(ConfigError, match="--executor dask"):
        make_executor("local", workers=2, scheduler_address="tcp://127.0.0.1:1")


def test_cli_rejects_table1_flags_for_other_experiments(tmp_path, capsys):
    from layered_locomotion.cli import main

    assert main(["experiment", "fig1", "--out", str(tmp_path), "--trials", "3"]) == 2
    assert "only for `experiment table1`" in capsys.readouterr().err
    assert main(["experiment", "table1", "--out", str(tmp_path), "--terrains", "ice"]) == 2
    assert "unknown terrains" in capsys.readouterr().err


# ------------------------------------------------------------- one real trial


def test_one_real_aliengo_trial(tmp_path):
    """A 1.5 s Aliengo trial through the default base config (~10 s)."""
    out = tmp_path / "real"
    cells = table1.run_table1(out, trials=1, payloads=[0], terrains=["flat"], variants=["stable"], duration_s=1.5,
                              base_config=table1.default_base_config(REPO), workers=1, quiet=True, plots=False,
                              allow_dirty=True)
    (record,) = read_trials(out)
    # On flat ground without a payload the stable MPC walks the whole trial.
    assert record["exception"] is None and record["error"] is None
    assert record["success"] is True and record["fell"] is False and record["fell_time_s"] is None
    assert record["sim_time_s"] == pytest.approx(1.5)
    assert record["fallbacks"]["wbc"] == 0
    assert math.isfinite(record["com_z_error"]) and 0 <= record["com_z_error"] < 0.005  # 0.6 mm measured
    sample = table1.sample_trial(record["seed"])
    assert record["command"]["forward_speed"] == sample.forward_speed and record["terrain_params"] == {"kind": "flat"}
    assert record["wall_time_s"] > 0 and record["real_time_factor"] > 0
    assert cells[0]["trials"] == 1 and cells[0]["success_rate"] == 1.0
    assert cells[0]["com_z_error_mean"] == pytest.approx(record["com_z_error"])


# ------------------------------------------------------------- provenance


def _git_repo(path: Path) -> Path:
    path.mkdir()
    for command in (["init", "-q"], ["config", "user.email", "t@t"], ["config", "user.name", "t"]):
        subprocess.run(["git", "-C", str(path), *command], check=True)
    (path / "code.py").write_text("x = 1\n")
    subprocess.run(["git", "-C", str(path), "add", "-A"], check=True)
    subprocess.run(["git", "-C", str(path), "commit", "-qm", "one"], check=True)
    return path


def test_provenance_records_the_commit_and_refuses_a_dirty_tree(tmp_path):
    from layered_locomotion.experiments.provenance import provenance

    repo = _git_repo(tmp_path / "repo")
    head = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    clean = provenance(repo)
    assert clean["commit"] == head and clean["dirty"] is False and clean["allow_dirty"] is False
    assert clean["numpy"] == np.__version__ and clean["casadi"] and clean["mujoco"] and clean["pinocchio"]
    (repo / "code.py").write_text("x = 2\n")
    with pytest.raises(ConfigError, match="uncommitted changes"):
        provenance(repo)
    dirty = provenance(repo, allow_dirty=True)
    assert dirty["dirty"] is True and dirty["allow_dirty"] is True
    assert provenance(tmp_path / "not_a_checkout")["commit"] is None


def test_campaign_records_provenance_and_resume_refuses_another_commit(tmp_path, base_config):
    repo = _git_repo(tmp_path / "repo")
    out = tmp_path / "run"
    campaign(out, base_config, allow_dirty=False, source=repo, trials=1)
    manifest = json.loads((out / "campaign.json").read_text())
    assert manifest["provenance"]["commit"] and manifest["provenance"]["dirty"] is False
    (repo / "code.py").write_text("x = 3\n")
    with pytest.raises(ConfigError, match="uncommitted"):
        campaign(out, base_config, allow_dirty=False, source=repo, trials=1)
    subprocess.run(["git", "-C", str(repo), "commit", "-qam", "two"], check=True)
    with pytest.raises(ConfigError, match="provenance"):
        campaign(out, base_config, allow_dirty=False, source=repo, trials=1)


def test_pooled_std_is_taken_over_every_time_sample():
    rng = np.random.default_rng(0)
    samples = [np.abs(rng.normal(0.01 * (i + 1), 0.002, size=100 + 50 * i)) for i in range(3)]
    records = [{"payload_kg": 0.0, "terrain": "flat", "variant": "stable", "success": True,
                "com_z_error": float(np.mean(x)), "com_z_error_square_mean": float(np.mean(x**2)),
                "com_z_error_samples": len(x)} for x in samples]
    cell = table1.aggregate(records, payloads=[0.0], terrains=["flat"], variants=["stable"])[0]
    assert cell["com_z_error_std_pooled"] == pytest.approx(float(np.std(np.concatenate(samples))), rel=1e-9)
    assert cell["com_z_error_std"] == pytest.approx(float(np.std([np.mean(x) for x in samples])))
    assert "[" in table1.format_table1([cell], variants=["stable"]).splitlines()[-1]
