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


def _forces_row_by_row(sim) -> np.ndarray:
    """Each foot's ground force from the current contact list and solve, one
    ``mj_contactForce`` per row rotated by the row's frame (the definition)."""
    import mujoco

    m, d = sim.model, sim.data
    forces, wrench = np.zeros((len(sim.foot_geoms), 3)), np.zeros(6)
    for row in range(d.ncon):
        geom1, geom2 = (int(g) for g in d.contact.geom[row])
        if sim.ground_geom[geom1] == sim.ground_geom[geom2]:
            continue
        foot = sim.geom_foot[geom2 if sim.ground_geom[geom1] else geom1]
        if foot < 0:
            continue
        mujoco.mj_contactForce(m, d, row, wrench)
        sign = 1.0 if sim.ground_geom[geom1] else -1.0  # the frame's force is geom1's on geom2
        forces[foot] += sign * (d.contact.frame[row].reshape(3, 3).T @ wrench[:3])
    return forces


STAND_ON_A_BOX = {"kind": "pyramid_stairs", "rise": 0.05, "go": 0.3, "levels": 1, "top_size": 2.0, "center": [0.0, 0.0]}


@pytest.mark.parametrize(
    "robot, terrain, lift, exercised",
    [
        ("aliengo", None, 0.0, "feet lift and land"),
        ("aliengo", STAND_ON_A_BOX, 0.07, "ground is geom2"),  # a foot sphere on a box
        ("g1", None, 0.0, "several rows per foot"),  # box soles
    ],
)
def test_measured_forces_are_the_row_by_row_forces_bit_for_bit(monkeypatch, robot, terrain, lift, exercised):
    import mujoco

    scenario = {"terrain": terrain} if terrain else {}
    height = build_layer(stack_dict(robot), "sim").robot.nominal_configuration()[2]
    start = [0.0, 0.0, height + lift]
    sim = build_layer(stack_dict(robot, **scenario), "sim", pd_gain_scale=5.0, initial_base_position=start)
    expected: list[np.ndarray] = []
    step1 = mujoco.mj_step1

    def step1_after_reading(m, d):  # between mj_step2 and mj_step1: this solve's contact list
        expected.append(_forces_row_by_row(sim))
        step1(m, d)

    monkeypatch.setattr(mujoco, "mj_step1", step1_after_reading)
    if robot == "aliengo":
        stand, lift_legs = _stepping_commands(sim)
    else:
        stand = lift_legs = _posture_command(sim.robot.nominal_configuration()[7:])
    state = sim.reset()
    np.testing.assert_array_equal(np.array(list(state.contact_forces.values())), _forces_row_by_row(sim))
    seen = {"feet lift and land": set(), "ground is geom2": False, "several rows per foot": False}
    for tick in range(400):
        command = lift_legs if terrain is None and tick >= 100 and (tick // 100) % 2 == 0 else stand
        state = sim.step(command, tick=tick, time=tick * sim.base_dt)
        measured = np.array([state.contact_forces[name] for name in sim.robot.contact_names])
        np.testing.assert_array_equal(measured, expected[-1], err_msg=f"tick {tick}")
        rows = sim._foot_rows
        seen["feet lift and land"].add(sum(state.contacts_active.values()))
        seen["ground is geom2"] |= bool(rows.ground_second)
        seen["several rows per foot"] |= not rows.one_per_foot
    assert not state.fallen
    assert len(seen[exercised]) > 1 if exercised == "feet lift and land" else seen[exercised]
