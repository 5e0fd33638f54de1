"""Headings: rotations about the world z axis, shared by planners and controllers."""

from __future__ import annotations

import math

import numpy as np


def yaw_rotation(yaw: float) -> np.ndarray:
    """Rotation by ``yaw`` [rad] about world z, (3, 3)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_of(rotation: np.ndarray) -> float:
    """Heading [rad] of a rotation matrix (the direction its x axis points in)."""
    return math.atan2(rotation[1, 0], rotation[0, 0])


def yaw_only(rotation: np.ndarray) -> np.ndarray:
    """The rotation about world z with the same heading as ``rotation``: the
    contact frame of a foot on flat ground (a point foot's body frame tilts
    with the leg, the ground does not)."""
    return yaw_rotation(yaw_of(rotation))
