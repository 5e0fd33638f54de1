"""Terrain geometry, shared by the simulator (which builds it) and planners
(which need the ground height under a foothold). No MuJoCo import."""

from __future__ import annotations

import numpy as np

from layered_locomotion.config.scenario import (
    FlatTerrain,
    PyramidStairsTerrain,
    RandomBoxesTerrain,
    SlopeTerrain,
    TerrainConfig,
)
from layered_locomotion.exceptions import ConfigError


def terrain_boxes(terrain: TerrainConfig, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Boxes of a terrain as ``(centre [m], half-size [m], pitch [rad])``.

    Deterministic given ``rng`` (only random boxes draw from it).
    """
    boxes: list[tuple[np.ndarray, np.ndarray, float]] = []
    if isinstance(terrain, FlatTerrain):
        return boxes
    if isinstance(terrain, PyramidStairsTerrain):
        cx, cy = terrain.center
        for level in range(1, terrain.levels + 1):
            # Level 1 is the widest; each box reaches the floor so steps are solid.
            half = terrain.top_size / 2 + (terrain.levels - level) * terrain.go
            height = level * terrain.rise
            boxes.append((np.array([cx, cy, height / 2]), np.array([half, half, height / 2]), 0.0))
        return boxes
    if isinstance(terrain, RandomBoxesTerrain):
        low, high = terrain.size_range
        h_low, h_high = terrain.height_range
        if low > high or h_low > h_high:
            raise ConfigError("range lower bound exceeds upper bound", path="scenario.terrain")
        placed, attempts = 0, 0
        while placed < terrain.count and attempts < 100 * max(terrain.count, 1):
            attempts += 1
            centre = rng.uniform(-1.0, 1.0, size=2) * np.array(terrain.region)
            side = rng.uniform(low, high, size=2)
            height = rng.uniform(h_low, h_high)
            if np.linalg.norm(centre) - np.linalg.norm(side) / 2 < terrain.clear_radius:
                continue
            boxes.append((np.array([*centre, height / 2]), np.array([*(side / 2), height / 2]), 0.0))
            placed += 1
        return boxes
    if isinstance(terrain, SlopeTerrain):
        angle = np.deg2rad(terrain.angle_deg)
        thickness = 0.1
        length = terrain.length / np.cos(angle)
        # Top surface passes through (start_x, 0); the box hangs below it.
        along = np.array([np.cos(angle), np.sin(angle)])
        normal = np.array([-np.sin(angle), np.cos(angle)])
        centre_xz = np.array([terrain.start_x, 0.0]) + along * length / 2 - normal * thickness / 2
        boxes.append(
            (
                np.array([centre_xz[0], 0.0, centre_xz[1]]),
                np.array([length / 2, terrain.width / 2, thickness / 2]),
                -angle,  # MuJoCo's pitch about +y lowers +x for positive angles
            )
        )
        return boxes
    raise ConfigError(f"unsupported terrain {terrain!r}", path="scenario.terrain")  # pragma: no cover


def terrain_rng(terrain: TerrainConfig, rng: np.random.Generator) -> np.random.Generator:
    """The generator a terrain's random geometry comes from: its own ``seed``
    when set, else one seeded from the run's generator; deterministic terrains
    draw nothing from ``rng``."""
    if not hasattr(terrain, "seed"):
        return rng
    seed = terrain.seed
    if seed is None:
        seed = int(rng.integers(0, 2**31 - 1))
    return np.random.default_rng(seed)


class TerrainHeight:
    """Ground height under a point [m]: the top of the highest box or slope
    covering it, else the floor (0).

    Args:
        boxes: ``(centre, half_size, pitch)`` from :func:`terrain_boxes`.
    """

    def __init__(self, boxes: list[tuple[np.ndarray, np.ndarray, float]]) -> None:
        self.boxes = boxes

    def __call__(self, x: float, y: float) -> float:
        height = 0.0
        for centre, half, pitch in self.boxes:
            if pitch == 0.0:
                if abs(x - centre[0]) <= half[0] and abs(y - centre[1]) <= half[1]:
                    height = max(height, centre[2] + half[2])
                continue
            # A box pitched about +y by ``pitch``: its top face in the x-z plane.
            along = np.array([np.cos(-pitch), np.sin(-pitch)])
            normal = np.array([-along[1], along[0]])
            top_centre = np.array([centre[0], centre[2]]) + normal * half[2]
            s = (x - top_centre[0]) / along[0]
            if abs(s) <= half[0] and abs(y - centre[1]) <= half[1]:
                height = max(height, float(top_centre[1] + s * along[1]))
        return height
