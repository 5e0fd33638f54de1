"""Small stacks for tests: a full-robot standing stack as a dict, and building
one of its layers alone."""

from __future__ import annotations

from typing import Any

import numpy as np

from layered_locomotion.config.stack import config_from_dict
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
