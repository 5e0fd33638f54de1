"""MuJoCo backend: the measured ground forces are the forces that acted.

Over one step the robot's linear momentum changes only by gravity and the
ground forces, so ``Σ_feet f = Δp / dt + M g`` at every step in which only the
feet touch the ground. Lifting and putting down legs changes MuJoCo's contact
list; a measurement that reads the constraint forces against the wrong
contact list breaks this identity (by hundreds of newtons) and the friction
cone exactly at those steps.
"""

from __future__ import annotations

import numpy as np
import pytest

from layered_locomotion.messages import GRAVITY, WbcCommand
from layered_locomotion.testing.stacks import build_layer_from_dict as build_layer
from layered_locomotion.testing.stacks import standing_stack_dict as stack_dict

pytestmark = pytest.mark.usefixtures("repo_cwd")

# Rotor inertia (MuJoCo's armature) is not in the Pinocchio model whose momentum
# the state reports: the identity holds to a fraction of a newton, not exactly.
MOMENTUM_TOLERANCE_N = 1.0


def _posture_command(positions: np.ndarray) -> WbcCommand:
    return WbcCommand(tick=0, joint_positions=positions, joint_velocities=np.zeros_like(positions))


def _stepping_commands(sim) -> tuple[WbcCommand, WbcCommand]:
    """Stand, and the same posture with the FL and RR feet lifted a few cm."""
    names = list(sim.robot.joint_names)
    stand = sim.robot.nominal_configuration()[7:]
    lifted = stand.copy()
    for leg in ("FL", "RR"):
        lifted[names.index(f"{leg}_thigh_joint")] += 0.25
        lifted[names.index(f"{leg}_calf_joint")] -= 0.4
    return _posture_command(stand), _posture_command(lifted)


def test_measured_forces_balance_the_momentum_change_while_feet_lift_and_land():
    sim = build_layer(stack_dict(), "sim", pd_gain_scale=5.0)
    stand, lift = _stepping_commands(sim)
    mass, dt, friction = sim.robot.mass, sim.base_dt, sim.robot.friction
    weight = -mass * np.asarray(GRAVITY)
    state = sim.reset()
    contact_counts, touching_counts = set(), set()
    for tick in range(1000):
        previous = state
        command = lift if tick >= 300 and (tick // 150) % 2 == 0 else stand
        state = sim.step(command, tick=tick, time=tick * dt)
        assert not state.fallen, f"tick {tick}: a body other than the feet touched the ground"
        contact_counts.add(int(sim.data.ncon))
        touching_counts.add(sum(state.contacts_active.values()))
        forces = np.array([state.contact_forces[name] for name in sim.robot.contact_names])
        assert forces[:, 2].min() >= -1e-9, f"tick {tick}: ground pulls a foot"
        tangential = np.linalg.norm(forces[:, :2], axis=1)
        assert np.all(tangential <= friction * forces[:, 2] + 1e-6), f"tick {tick}: outside the friction cone"
        expected = (state.centroidal.linear_momentum - previous.centroidal.linear_momentum) / dt + weight
        np.testing.assert_allclose(forces.sum(axis=0), expected, atol=MOMENTUM_TOLERANCE_N, err_msg=f"tick {tick}")
    # The test saw the contact list change: feet lifted and landed.
    assert len(contact_counts) > 1 and {2, 4} <= touching_counts


def test_standing_forces_carry_the_weight():
    sim = build_layer(stack_dict(), "sim", pd_gain_scale=5.0)
    stand, _ = _stepping_commands(sim)
    state = sim.reset()
    totals = []
    for tick in range(600):
        state = sim.step(stand, tick=tick, time=tick * sim.base_dt)
        if tick >= 400:
            forces = np.array(list(state.contact_forces.values()))
            assert forces[:, 2].min() > 0.0  # every foot carries load
            totals.append(forces.sum(axis=0))
    mean = np.mean(totals, axis=0)
    assert mean[2] == pytest.approx(9.81 * sim.robot.mass, rel=2e-3)
    assert np.abs(mean[:2]).max() < 0.5
    for name, force in sim.contact_forces().items():  # the same forces as the last state's
        np.testing.assert_array_equal(force, state.contact_forces[name])
