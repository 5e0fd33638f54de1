"""The whole-body QP's solver choice: ``wbc.qp_solver`` = proxsuite (default)
or a qpsolvers solver; same torques, names checked, failures through the fallback."""

from __future__ import annotations

import numpy as np
import pytest

from layered_locomotion.config.stack import config_from_dict
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.testing.fakes import constant_mpc
from layered_locomotion.testing.stacks import build_layer_from_dict as build_layer
from layered_locomotion.testing.stacks import moving_stand
from layered_locomotion.testing.stacks import standing_stack_dict as stack_dict
from layered_locomotion.wbc.qp_backends import installed_qpsolvers

pytestmark = pytest.mark.usefixtures("repo_cwd")

# The declared dependencies' solvers (pyproject: piqp, proxsuite), at their default accuracy.
DECLARED = [name for name in ("piqp", "proxqp") if name in installed_qpsolvers()]


def _stepped(robot: str = "aliengo", *, ticks: int = 3, **wbc_options):
    """A standing robot, a constant MPC; the controller stepped ``ticks`` times
    on the same state (warm starts too). Returns the controller and its commands."""
    wbc, state, plan, share = moving_stand(robot, **wbc_options)  # moving: not the trivial standing solution
    commands = []
    for k in range(ticks):
        mpc = constant_mpc(state, wbc.robot.corners(), tick=5 * k, force_per_corner=share)
        commands.append(wbc.step(state, plan, mpc, tick=5 * k, time=0.005 * k))
    return wbc, commands


@pytest.mark.parametrize("robot", ["aliengo", "g1"])
@pytest.mark.parametrize("solver", DECLARED)
def test_qpsolvers_backend_gives_proxsuites_torques(robot, solver):
    # ProxSuite solved tightly: at its default eps_abs = 1e-6 the torques are
    # within ~1e-3 N m of the exact ones on this moving state.
    default, default_commands = _stepped(robot, eps_abs=1e-10)
    other, other_commands = _stepped(robot, qp_solver=solver)
    assert default.last_status == "PROXQP_SOLVED"
    assert other.last_status == f"{solver}: solved" and other.fallback_count == 0
    for ours, theirs in zip(default_commands, other_commands):
        assert np.abs(ours.joint_torques).max() > 1.0  # [N m]: a real comparison
        np.testing.assert_allclose(theirs.joint_torques, ours.joint_torques, rtol=0.0, atol=1e-5)
        np.testing.assert_allclose(theirs.joint_positions, ours.joint_positions, rtol=0.0, atol=1e-8)
    for name, forces in default.last_forces.items():
        np.testing.assert_allclose(other.last_forces[name], forces, rtol=0.0, atol=1e-4)


@pytest.mark.parametrize("solver", DECLARED)
def test_qp_solver_options_reach_the_solver(solver):
    _, exact = _stepped(eps_abs=1e-10, ticks=1)
    _, tight = _stepped(qp_solver=solver, qp_solver_options={"eps_abs": 1e-10, "eps_rel": 0.0}, ticks=1)
    # At their default tolerances both solvers are 1e-6 to 2e-6 N m off here.
    assert np.abs(tight[0].joint_torques - exact[0].joint_torques).max() < 3e-7


@pytest.mark.parametrize("name", ["not_a_solver", "gurobi_but_misspelt", "PROXSUITE"])
def test_unknown_qp_solver_is_a_config_error_listing_the_available_ones(name):
    data = stack_dict("aliengo")
    data["wbc"] = {"kind": "whole_body_qp", "qp_solver": name}
    with pytest.raises(ConfigError, match="wbc.qp_solver") as raised:
        config_from_dict(data)
    message = str(raised.value)
    assert repr(name) in message
    for available in ("proxsuite", *installed_qpsolvers()):
        assert available in message


def test_uninstalled_qpsolvers_solver_is_rejected(monkeypatch):
    import qpsolvers

    monkeypatch.setattr(qpsolvers, "available_solvers", [s for s in qpsolvers.available_solvers if s != "piqp"])
    data = stack_dict("aliengo")
    data["wbc"] = {"kind": "whole_body_qp", "qp_solver": "piqp"}
    with pytest.raises(ConfigError, match="'piqp' is not"):
        config_from_dict(data)


@pytest.mark.parametrize("solver", DECLARED[:1])
def test_infeasible_qpsolvers_problem_falls_back(solver):
    # No torque and no contact force can hold the feet against gravity.
    wbc, commands = _stepped(qp_solver=solver, torque_limit_scale=1e-4, max_normal_force=1e-3, ticks=2)
    assert wbc.fallback_count == 2 and wbc.last_status == f"{solver}: no solution"
    nominal = wbc.robot.nominal_configuration()[7:]
    assert all(np.array_equal(c.joint_positions, nominal) for c in commands)


@pytest.mark.parametrize("solver", DECLARED[:1])
def test_a_raising_qpsolvers_solve_reuses_the_last_good_torques(solver, monkeypatch):
    import qpsolvers

    wbc, (good,) = _stepped(qp_solver=solver, ticks=1)
    assert wbc.fallback_count == 0

    def broken(*args, **kwargs):
        raise qpsolvers.SolverError("the solver crashed")

    monkeypatch.setattr(qpsolvers, "solve_problem", broken)
    data = stack_dict("aliengo")
    sim, planner = build_layer(data, "sim"), build_layer(data, "planner")
    state = sim.reset()
    planner.reset(initial_state=state)
    plan = planner.step(state, tick=0, time=0.0)
    mpc = constant_mpc(state, wbc.robot.corners(), tick=5, force_per_corner=np.array([0.0, 0.0, 50.0]))
    command = wbc.step(state, plan, mpc, tick=5, time=0.005)
    assert wbc.fallback_count == 1
    assert wbc.last_status.startswith("error: SolverError: the solver crashed")
    np.testing.assert_array_equal(command.joint_torques, good.joint_torques)
