"""The whole-body QP's fallback: when a solve fails, the last good torques are
applied again (joint references at the nominal posture) and the failure is
counted, in the controller and in the run's result.

The failure is a real one: a measurement with every joint spinning at
100 rad/s (a glitching encoder) asks the held feet for accelerations no
torque within the limits can give, and ProxQP reports the QP infeasible."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from layered_locomotion.config.stack import config_from_dict
from layered_locomotion.scheduler import Stack
from layered_locomotion.scheduler.loop import build_layer, layer_context
from layered_locomotion.sim.mujoco_backend import MujocoSimulator
from layered_locomotion.testing.fakes import constant_mpc
from layered_locomotion.testing.stacks import build_layer_from_dict, standing_stack_dict

pytestmark = pytest.mark.usefixtures("repo_cwd")

SPIN = 100.0  # [rad/s] on every joint in the glitched measurement


def spinning(state):
    qvel = state.qvel.copy()
    qvel[6:] = SPIN
    return replace(state, qvel=qvel)


def test_a_failed_solve_reuses_the_last_good_torques():
    data = standing_stack_dict("aliengo")
    sim, planner, wbc = (build_layer_from_dict(data, layer) for layer in ("sim", "planner", "wbc"))
    state = sim.reset()
    planner.reset(initial_state=state)
    wbc.reset(initial_state=state)
    plan = planner.step(state, tick=0, time=0.0)
    corners = wbc.robot.corners()
    weight_share = np.array([0.0, 0.0, 9.81 * wbc.mass / sum(len(c) for c in corners.values())])
    mpc = constant_mpc(state, corners, tick=0, force_per_corner=weight_share)
    good = wbc.step(state, plan, mpc, tick=0, time=0.0)
    assert wbc.last_status == "PROXQP_SOLVED" and wbc.fallback_count == 0

    failed = wbc.step(spinning(state), plan, mpc, tick=5, time=0.005)
    assert "INFEASIBLE" in wbc.last_status and wbc.fallback_count == 1
    np.testing.assert_array_equal(failed.joint_torques, good.joint_torques)
    np.testing.assert_array_equal(failed.joint_positions, sim.robot.nominal_configuration()[7:])
    assert np.all(failed.joint_velocities == 0.0)
    assert failed.contacts_active == good.contacts_active

    # The next good measurement is solved again; a later failure reuses that newer solution.
    moved = replace(state, qvel=state.qvel + 0.05)
    recovered = wbc.step(moved, plan, mpc, tick=10, time=0.01)
    assert wbc.last_status == "PROXQP_SOLVED" and wbc.fallback_count == 1
    assert not np.array_equal(recovered.joint_torques, good.joint_torques)
    again = wbc.step(spinning(state), plan, mpc, tick=15, time=0.015)
    assert wbc.fallback_count == 2
    np.testing.assert_array_equal(again.joint_torques, recovered.joint_torques)


GLITCH_TICK = 105  # a WBC tick (every 5) between two MPC/planner ticks (every 20)


class GlitchingMujoco(MujocoSimulator):
    """Reports the spinning measurement at ``GLITCH_TICK``; the physics is untouched."""

    def step(self, command, *, tick, time):
        state = super().step(command, tick=tick, time=time)
        return spinning(state) if state.tick == GLITCH_TICK else state


def test_a_failed_solve_in_a_run_is_counted_and_holds_the_torques():
    data = standing_stack_dict("aliengo")
    data["mpc"] = {"kind": "nominal", "horizon_knots": 10, "knot_dt": 0.05}
    data["schedule"]["duration_s"] = 0.2
    config = config_from_dict(data)
    rng = np.random.default_rng(0)
    planner, mpc, wbc = (build_layer(config, layer, rng=rng) for layer in ("planner", "mpc", "wbc"))
    sim = GlitchingMujoco(config.sim, layer_context(config, "sim", rng))
    result = Stack(config=config, planner=planner, mpc=mpc, wbc=wbc, sim=sim).run()
    assert result.success, result.error
    assert result.call_counts["wbc"] == 40 and result.fallbacks["wbc"] == 1
    assert result.summary()["fallbacks"]["wbc"] == 1
    assert result.fallbacks["mpc"] == 0  # the glitch reached the WBC only
    # Row k + 1 of the log holds the command the simulator applied at tick k.
    torques = result.log["joint_torques"]
    held = torques[GLITCH_TICK + 1 : GLITCH_TICK + 6]
    last_good = torques[GLITCH_TICK - 4 : GLITCH_TICK + 1]  # ticks 100-104: the tick-100 solution
    np.testing.assert_array_equal(held, last_good)
    np.testing.assert_array_equal(held, np.tile(torques[GLITCH_TICK], (5, 1)))
    # Every good solve gives new torques (so the equality above is the fallback's doing).
    assert not np.array_equal(torques[GLITCH_TICK - 4], torques[GLITCH_TICK - 9])
    assert not np.array_equal(torques[GLITCH_TICK + 6], torques[GLITCH_TICK])
