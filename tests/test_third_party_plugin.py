"""A plugin outside this repository is found through a real entry point."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from layered_locomotion import registry
from layered_locomotion.testing.distributions import write_distribution
from layered_locomotion.config.stack import config_from_dict

PLUGIN_SOURCE = '''
from typing import Literal
from layered_locomotion.centroidal.mpc_config import CentroidalMpcConfig


class DampedMpcConfig(CentroidalMpcConfig):
    """A third-party variant: the nominal problem with a stronger force-rate weight."""

    kind: Literal["damped"] = "damped"
    extra_rate_weight: float = 100.0

    def build(self, context):
        from my_mpc_plugin.controller import DampedMpc
        return DampedMpc(self, context)
'''

CONTROLLER_SOURCE = '''
import casadi
from layered_locomotion.centroidal.mpc_base import OcpMpc


class DampedMpc(OcpMpc):
    problem_name = "damped_mpc"

    def extend(self, ocp, builder):
        for forces in ocp.forces.values():
            for force in forces:
                builder.add_cost(self.config.extra_rate_weight * casadi.sumsqr(force[:, 1:] - force[:, :-1]))
'''


@pytest.fixture
def plugin_path(tmp_path, monkeypatch):
    write_distribution(
        tmp_path, package="my_mpc_plugin", modules={"config": PLUGIN_SOURCE, "controller": CONTROLLER_SOURCE},
        entry_points={"layered_locomotion.mpc": {"damped": "my_mpc_plugin.config:DampedMpcConfig"}},
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    registry.refresh()
    yield tmp_path
    registry.refresh()


def test_third_party_mpc_is_discovered_and_builds(plugin_path):
    assert "damped" in registry.installed_kinds("mpc")
    config = config_from_dict(
        {
            "planner": {"kind": "footsteps", "footsteps": "builtin:stand"},
            "mpc": {"kind": "damped", "horizon_knots": 4, "extra_rate_weight": 5.0},
            "wbc": {"kind": "passthrough"},
            "sim": {"kind": "centroidal"},
            "schedule": {"rates": {"planner": 10, "mpc": 10, "wbc": 1000, "sim": 1000}, "duration_s": 0.3},
        }
    )
    assert type(config.mpc).__name__ == "DampedMpcConfig"
    from layered_locomotion.scheduler import build_stack

    result = build_stack(config).run()
    assert result.success and result.call_counts["mpc"] == 3
    assert type(build_stack(config).mpc).__name__ == "DampedMpc"


def test_the_plugins_extension_changes_the_solution(plugin_path):
    """The plugin's ``extend`` cost reaches the solved problem: the stance foot's
    force changes less from knot to knot than the nominal's, and with a zero
    weight the solution is the nominal's."""
    from layered_locomotion.testing.problems import build_reduced_mpc, fig1_single_support

    plan, state, time = fig1_single_support()

    def solve(kind, **options):
        mpc = build_reduced_mpc(kind, horizon_knots=10, **options)
        mpc.reset(initial_state=state)
        solution = mpc.step(state, plan, tick=state.tick, time=time)
        assert solution.stats.success, kind
        return solution

    def stance_force_rate(solution) -> float:  # Σ_k ‖f_{k+1} − f_k‖² over the right foot's corners [N²]
        return float(np.sum(np.diff(solution.corner_forces["right_foot"], axis=0) ** 2))

    nominal = solve("nominal")
    damped = solve("damped", extra_rate_weight=100.0)
    unweighted = solve("damped", extra_rate_weight=0.0)
    assert stance_force_rate(damped) < 0.5 * stance_force_rate(nominal)  # 1.2e3 vs 5.9e3 measured
    for name, forces in nominal.corner_forces.items():
        np.testing.assert_allclose(unweighted.corner_forces[name], forces, rtol=0, atol=1e-6)
    assert not np.allclose(damped.com_position, nominal.com_position, rtol=0, atol=1e-3)


def test_cli_lists_the_third_party_kind(plugin_path):
    env_path = f"{plugin_path}"
    out = subprocess.run(
        [sys.executable, "-m", "layered_locomotion.cli", "plugins"],
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "PYTHONPATH": env_path},
        check=True,
    )
    assert "damped" in out.stdout and "stable" in out.stdout
