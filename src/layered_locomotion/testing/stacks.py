"""Small stacks for tests: a full-robot standing stack as a dict, building
one of its layers alone, a moving standing robot for the whole-body QP, and
a walking config shortened to three steps."""

from __future__ import annotations

from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np

from layered_locomotion.config.stack import config_from_dict, load_config
from layered_locomotion.scheduler.loop import Stack, build_stack
from layered_locomotion.scheduler.loop import build_layer as _build_layer


def standing_stack_dict(robot: str = "aliengo", **scenario: Any) -> dict:
    """Stand planner -> stable MPC -> whole-body QP -> MuJoCo for ``robot``, 1 s."""
    return {
        "robot": {"kind": "model", "name": robot},
        "schedule": {"rates": {"planner": 50, "mpc": 50, "wbc": 200, "sim": 1000}, "duration_s": 1.0},
        "planner": {"kind": "stand"},
        "mpc": {"kind": "stable", "horizon_knots": 10, "knot_dt": 0.05},
        "wbc": {"kind": "whole_body_qp"},
        "sim": {"kind": "mujoco"},
        "scenario": scenario,
    }


def build_layer_from_dict(data: dict, layer: str, *, seed: int = 0, **options: Any) -> Any:
    """Validate ``data`` with ``options`` merged into ``data[layer]`` and build that layer."""
    data = dict(data)
    data[layer] = {**data[layer], **options}
    return _build_layer(config_from_dict(data), layer, rng=np.random.default_rng(seed))


class MovingStand(NamedTuple):
    """A reset whole-body controller with a standing robot that moves.

    Attributes:
        wbc: the controller, reset on ``state``.
        state: the robot standing at its nominal pose with random joint and
            base velocities (std 0.3, seeded), so that no QP is trivial.
        plan: the stand planner's plan for ``state`` at t = 0.
        force_per_corner: each corner's share of the weight [N], (3,), for a
            constant MPC (``testing.fakes.constant_mpc``).
    """

    wbc: Any
    state: Any
    plan: Any
    force_per_corner: np.ndarray


def moving_stand(robot: str = "aliengo", **wbc_options: Any) -> MovingStand:
    """Build the standing stack's simulator, planner and controller (with
    ``wbc_options``) for ``robot`` and return a :class:`MovingStand`."""
    data = standing_stack_dict(robot)
    sim, planner = build_layer_from_dict(data, "sim"), build_layer_from_dict(data, "planner")
    wbc = build_layer_from_dict(data, "wbc", **wbc_options)
    state = sim.reset()
    planner.reset(initial_state=state)
    wbc.reset(initial_state=state)
    qvel = state.qvel + np.random.default_rng(0).normal(scale=0.3, size=state.qvel.size)
    state = replace(state, qvel=qvel)
    plan = planner.step(state, tick=0, time=0.0)
    corners = sum(len(c) for c in wbc.robot.corners().values())
    return MovingStand(wbc, state, plan, np.array([0.0, 0.0, 9.81 * wbc.mass / corners]))


SHORT_WALK = ("schedule.duration_s=3.0", "planner.start_time=0.5", "planner.shift_s=0.4", "planner.steps=3")
"""Overrides that make a walking config (``walk`` or ``placo_walk`` planner)
three steps in 3 s."""


def run_short_walk(config_path: str) -> tuple[Stack, Any]:
    """Build the walking config at ``config_path`` with :data:`SHORT_WALK` and
    run it; returns the stack and its ``RunResult``."""
    stack = build_stack(load_config(config_path, overrides=list(SHORT_WALK)))
    return stack, stack.run()
