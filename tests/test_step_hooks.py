"""Step hooks: how often and in which order the loop calls them, and what
they may change (the simulator's command, the controllers' measurement,
skipped controller calls)."""

from __future__ import annotations

from collections import Counter
from dataclasses import replace

import numpy as np
import pytest

from layered_locomotion.config.stack import StackConfig
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.scheduler import LayerStep, Stack, StepHook, build_layer
from layered_locomotion.testing.fakes import EventLog, FakeMpc, FakePlanner, FakeSim, FakeWbc

RATES = {"planner": 10, "mpc": 50, "wbc": 200, "sim": 1000}


def config(*, rates=RATES, duration_s: float = 1.0, delay_mpc: int = 0) -> StackConfig:
    return StackConfig.model_validate({
        "schedule": {"rates": rates, "duration_s": duration_s, "delay_ticks": {"mpc": delay_mpc}},
        "planner": {"kind": "footsteps"}, "mpc": {"kind": "nominal"},
        "wbc": {"kind": "passthrough"}, "sim": {"kind": "centroidal"},
    })


def fake_stack(stack_config: StackConfig, *, hooks=(), wbc=None) -> tuple[Stack, EventLog]:
    log = EventLog()
    stack = Stack(config=stack_config, planner=FakePlanner(log), mpc=FakeMpc(log), wbc=wbc or FakeWbc(log),
                  sim=FakeSim(log, base_dt=stack_config.schedule.base_dt, period_ticks=1), hooks=hooks)
    return stack, log


class CountingHook(StepHook):
    """Appends ``(hook name, method, layer, tick)`` to a shared list."""

    def __init__(self, name: str, calls: list) -> None:
        self.name, self.calls = name, calls

    def after_reset(self, step: LayerStep) -> None:
        self.calls.append((self.name, "after_reset", step.layer, step.tick))

    def before_layer(self, step: LayerStep) -> None:
        self.calls.append((self.name, "before_layer", step.layer, step.tick))

    def after_layer(self, step: LayerStep) -> None:
        self.calls.append((self.name, "after_layer", step.layer, step.tick))

    def after_tick(self, *, tick: int, time: float) -> None:
        assert time == pytest.approx(tick * 1e-3)
        self.calls.append((self.name, "after_tick", None, tick))

    def after_run(self) -> None:
        self.calls.append((self.name, "after_run", None, None))


def test_each_method_runs_once_per_firing_of_its_layer():
    calls: list = []
    stack, log = fake_stack(config(), hooks=[CountingHook("a", calls)])
    result = stack.run()
    assert result.success
    counts = Counter((method, layer) for _, method, layer, _ in calls)
    expected_firings = {"planner": 10, "mpc": 50, "wbc": 200, "sim": 1000}
    for layer, firings in expected_firings.items():
        assert counts["before_layer", layer] == counts["after_layer", layer] == firings == log.count(layer)
    assert counts["after_tick", None] == 1000
    assert counts["after_reset", "sim"] == counts["after_run", None] == 1
    assert calls[0][1] == "after_reset" and calls[-1][1] == "after_run"


def test_a_layer_waiting_for_its_input_does_not_fire_and_calls_no_hook():
    calls: list = []
    stack, _ = fake_stack(config(delay_mpc=1), hooks=[CountingHook("a", calls)])
    stack.run()
    wbc_ticks = [tick for _, method, layer, tick in calls if method == "before_layer" and layer == "wbc"]
    assert wbc_ticks[0] == 5 and len(wbc_ticks) == 199  # the first MPC solution arrives at tick 1


def test_order_within_a_tick_and_across_hooks():
    calls: list = []
    stack, _ = fake_stack(config(), hooks=[CountingHook("a", calls)])
    stack.add_hook(CountingHook("b", calls))
    stack.run()
    tick_0 = [(name, method, layer) for name, method, layer, tick in calls if tick == 0 and method != "after_reset"]
    expected = []
    for layer in ("planner", "mpc", "wbc", "sim"):
        for method in ("before_layer", "after_layer"):
            expected += [("a", method, layer), ("b", method, layer)]
    expected += [("a", "after_tick", None), ("b", "after_tick", None)]
    assert tick_0 == expected
    tick_1 = [(name, method, layer) for name, method, layer, tick in calls if tick == 1]
    assert tick_1 == [("a", "before_layer", "sim"), ("b", "before_layer", "sim"),
                      ("a", "after_layer", "sim"), ("b", "after_layer", "sim"),
                      ("a", "after_tick", None), ("b", "after_tick", None)]


class SkipMpc(StepHook):
    """Fails every other MPC call."""

    def before_layer(self, step: LayerStep) -> None:
        if step.layer == "mpc" and step.tick % 40 == 0:
            step.skip()


def test_a_skipped_call_is_an_injected_failure():
    stack, log = fake_stack(config(), hooks=[SkipMpc()])
    result = stack.run()
    assert result.success
    assert log.ticks("mpc") == list(range(20, 1000, 40))
    assert result.injected_failures["mpc"] == result.fallbacks["mpc"] == 25
    assert result.call_counts["mpc"] == 25


def test_a_hook_cannot_skip_the_simulator():
    class SkipSim(StepHook):
        def before_layer(self, step: LayerStep) -> None:
            if step.layer == "sim":
                step.skip()

    stack, log = fake_stack(config(), hooks=[SkipSim()])
    result = stack.run()
    assert not result.completed and "cannot skip the simulator" in result.error
    assert log.count("sim") == 0


def test_a_non_hook_is_refused():
    stack, _ = fake_stack(config())
    with pytest.raises(ConfigError, match="StepHook"):
        stack.add_hook(object())


class SeeingWbc(FakeWbc):
    def __init__(self, log: EventLog) -> None:
        super().__init__(log)
        self.heights: list[float] = []

    def step(self, state, plan, mpc, *, tick, time):
        self.heights.append(float(state.centroidal.com_position[2]))
        return super().step(state, plan, mpc, tick=tick, time=time)


class BiasedHeight(StepHook):
    """A sensor bias: the controllers see the CoM 1 cm high."""

    def after_layer(self, step: LayerStep) -> None:
        if step.layer == "sim":
            c = step.measurement.centroidal
            step.measurement = replace(step.measurement, centroidal=replace(c, com_position=c.com_position + [0, 0, 0.01]))


def test_a_hook_changes_what_the_controllers_measure_not_the_log():
    log = EventLog()
    wbc = SeeingWbc(log)
    stack, _ = fake_stack(config(), hooks=[BiasedHeight()], wbc=wbc)
    result = stack.run()
    assert wbc.heights[0] == pytest.approx(0.5)  # tick 0: the reset's measurement, unbiased
    assert wbc.heights[1:] == pytest.approx([0.51] * (len(wbc.heights) - 1))
    assert np.all(result.log["com"][:, 2] == 0.5)


class FootPush(StepHook):
    """A user disturbance: ``force`` [N] added to every corner force the
    simulator receives on ``[start_s, stop_s)``."""

    def __init__(self, force, *, start_s: float, stop_s: float) -> None:
        self.force, self.start_s, self.stop_s = np.asarray(force, float), start_s, stop_s

    def before_layer(self, step: LayerStep) -> None:
        command = step.command
        if step.layer == "sim" and self.start_s - 1e-9 <= step.time < self.stop_s - 1e-9 and command.corner_forces:
            step.command = replace(command, corner_forces={n: f + self.force for n, f in command.corner_forces.items()})


def test_a_user_disturbance_hook_pushes_the_simulated_robot():
    stack_config = config(duration_s=0.5)

    def run(hooks):
        log = EventLog()
        stack = Stack(config=stack_config, planner=FakePlanner(log), mpc=FakeMpc(log), wbc=FakeWbc(log),
                      sim=build_layer(stack_config, "sim"), hooks=hooks)
        return stack.run(stop_on_fall=False)

    plain = run([])
    pushed = run([FootPush([5.0, 0.0, 0.0], start_s=0.2, stop_s=0.3)])
    mass = stack_config.robot.mass
    # Two feet of one corner each, 5 N for 100 ticks of 1 ms: an impulse of 1 N s along x.
    impulse = mass * (pushed.log["com_velocity"][-1] - plain.log["com_velocity"][-1])
    assert impulse == pytest.approx([1.0, 0.0, 0.0], abs=1e-9)
    assert pushed.log["com"][-1, 0] - plain.log["com"][-1, 0] > 1e-3


class BasePush(StepHook):
    """A user disturbance on the MuJoCo simulator: ``force`` [N] on the base
    through MuJoCo's ``xfrc_applied`` on ``[start_s, stop_s)`` (the hook is given
    the simulator, as a dm_control hook is given the physics)."""

    def __init__(self, sim, force, *, start_s: float, stop_s: float) -> None:
        self.sim, self.force, self.start_s, self.stop_s = sim, np.asarray(force, float), start_s, stop_s

    def before_layer(self, step: LayerStep) -> None:
        if step.layer == "sim":
            on = self.start_s - 1e-9 <= step.time < self.stop_s - 1e-9
            self.sim.data.xfrc_applied[self.sim.root_body, :3] = self.force if on else 0.0


@pytest.mark.usefixtures("repo_cwd")
def test_a_user_disturbance_hook_pushes_the_mujoco_robot_in_flight():
    from layered_locomotion.testing.stacks import standing_stack_dict

    data = standing_stack_dict()
    data["schedule"]["duration_s"] = 0.3
    data["sim"] = {"kind": "mujoco", "initial_base_position": [0.0, 0.0, 3.0]}
    stack_config = StackConfig.model_validate(data)

    def run(push: bool):
        log = EventLog()
        sim = build_layer(stack_config, "sim")
        hooks = [BasePush(sim, [0.0, 50.0, 0.0], start_s=0.05, stop_s=0.15)] if push else []
        stack = Stack(config=stack_config, planner=FakePlanner(log), mpc=FakeMpc(log), wbc=FakeWbc(log), sim=sim,
                      hooks=hooks)
        return stack.run(), sim.robot.mass

    (plain, mass), (pushed, _) = run(False), run(True)
    assert plain.success and pushed.success
    # In the air the only horizontal force is the push: Δp = F Δt.
    impulse = mass * (pushed.log["com_velocity"][-1] - plain.log["com_velocity"][-1])
    assert impulse == pytest.approx([0.0, 50.0 * 0.1, 0.0], abs=1e-3)
