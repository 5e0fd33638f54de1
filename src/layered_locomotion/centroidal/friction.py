"""Linearised friction cones."""

from __future__ import annotations

import numpy as np


def linearized_cone(mu: float) -> np.ndarray:
    """Rows ``A`` such that ``A f_local <= 0`` is the 4-facet pyramid
    ``|fx| <= mu fz, |fy| <= mu fz`` together with ``fz >= 0``.

    Args:
        mu: friction coefficient (> 0).

    Returns:
        (5, 3) matrix acting on a force in the contact frame.
    """
    if mu <= 0:
        raise ValueError(f"friction coefficient must be positive, got {mu}")
    return np.array(
        [
            [1.0, 0.0, -mu],
            [-1.0, 0.0, -mu],
            [0.0, 1.0, -mu],
            [0.0, -1.0, -mu],
            [0.0, 0.0, -1.0],
        ]
    )


def cone_violation(force_world: np.ndarray, rotation: np.ndarray, mu: float) -> float:
    """Largest violation [N] of the linearised cone by a world-frame force
    (<= 0 means inside)."""
    return float(np.max(linearized_cone(mu) @ (rotation.T @ np.asarray(force_world))))
