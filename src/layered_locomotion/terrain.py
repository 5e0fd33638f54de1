"""Terrain geometry, shared by the simulator (which adds it to its scene) and
planners (which need the ground height under a foothold). No MuJoCo import
at module level.

A terrain kind's config (:class:`~layered_locomotion.config.scenario.TerrainConfig`)
builds a :class:`Terrain`; the built-in kinds are made of boxes
(:class:`BoxTerrain`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np

from layered_locomotion.exceptions import ConfigError

if TYPE_CHECKING:
    import mujoco

    from layered_locomotion.config.scenario import (
        PyramidStairsTerrain,
        RandomBoxesTerrain,
        SlopeTerrain,
        TerrainConfig,
    )

Box = tuple[np.ndarray, np.ndarray, float]
"""A terrain box: ``(centre [m], half-size [m], pitch about +y [rad])``."""


class Terrain(ABC):
    """Built terrain geometry: what the simulator adds to its world and the
    heights a planner may know."""

    @abstractmethod
    def add_to_scene(self, spec: "mujoco.MjSpec", *, friction: float) -> int:
        """Add the geometry to a MuJoCo spec as static geoms (in the body
        :func:`~layered_locomotion.sim.mujoco_scene_builder.terrain_body`
        gives, so they count as ground), with sliding friction ``friction``;
        return how many geoms were added."""

    @abstractmethod
    def heights(self) -> "TerrainHeight":
        """The ground height under a point, for planners."""


class BoxTerrain(Terrain):
    """A terrain made of boxes on the floor.

    Args:
        boxes: ``(centre, half_size, pitch)`` of each box.
        label: the boxes' geoms are named ``<label> 1``, ``<label> 2``, ...
    """

    def __init__(self, boxes: list[Box], *, label: str = "terrain box") -> None:
        self.boxes = boxes
        self.label = label

    def add_to_scene(self, spec: "mujoco.MjSpec", *, friction: float) -> int:
        from layered_locomotion.sim.mujoco_scene_builder import add_boxes

        return add_boxes(spec, self.boxes, friction=friction, label=self.label)

    def heights(self) -> "TerrainHeight":
        return TerrainHeight(self.boxes)


def terrain_boxes(terrain: "TerrainConfig", rng: np.random.Generator) -> list[Box]:
    """Boxes of a terrain made of boxes as ``(centre [m], half-size [m], pitch [rad])``.

    Deterministic given ``rng`` (only random boxes draw from it).

    Raises:
        ConfigError: the terrain kind does not build a :class:`BoxTerrain`.
    """
    built = terrain.build(rng)
    if not isinstance(built, BoxTerrain):
        raise ConfigError(f"terrain {terrain.kind!r} is not made of boxes", path="scenario.terrain")
    return built.boxes


def pyramid_stairs_boxes(terrain: "PyramidStairsTerrain") -> list[Box]:
    """Square steps rising towards a flat top; each box reaches the floor."""
    boxes: list[Box] = []
    cx, cy = terrain.center
    for level in range(1, terrain.levels + 1):
        # Level 1 is the widest; each box reaches the floor so steps are solid.
        half = terrain.top_size / 2 + (terrain.levels - level) * terrain.go
        height = level * terrain.rise
        boxes.append((np.array([cx, cy, height / 2]), np.array([half, half, height / 2]), 0.0))
    return boxes


def random_boxes(terrain: "RandomBoxesTerrain", rng: np.random.Generator) -> list[Box]:
    """Boxes of random size and height, none within ``clear_radius`` of the origin."""
    low, high = terrain.size_range
    h_low, h_high = terrain.height_range
    if low > high or h_low > h_high:
        raise ConfigError("range lower bound exceeds upper bound", path="scenario.terrain")
    boxes: list[Box] = []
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


def slope_boxes(terrain: "SlopeTerrain") -> list[Box]:
    """One thin box pitched by ``angle_deg`` whose top leaves the floor at ``start_x``."""
    angle = np.deg2rad(terrain.angle_deg)
    thickness = 0.1
    length = terrain.length / np.cos(angle)
    # Top surface passes through (start_x, 0); the box hangs below it.
    along = np.array([np.cos(angle), np.sin(angle)])
    normal = np.array([-np.sin(angle), np.cos(angle)])
    centre_xz = np.array([terrain.start_x, 0.0]) + along * length / 2 - normal * thickness / 2
    return [
        (
            np.array([centre_xz[0], 0.0, centre_xz[1]]),
            np.array([length / 2, terrain.width / 2, thickness / 2]),
            -angle,  # MuJoCo's pitch about +y lowers +x for positive angles
        )
    ]


def terrain_rng(terrain: "TerrainConfig", rng: np.random.Generator) -> np.random.Generator:
    """The generator a terrain's random geometry comes from
    (:meth:`~layered_locomotion.config.scenario.TerrainConfig.generator`)."""
    return terrain.generator(rng)


def planner_heights(terrain: "TerrainConfig") -> "TerrainHeight":
    """Ground heights a planner can know: those of terrains ``known_to_planner``
    (a random terrain without a seed is unknown to the planner: flat)."""
    if not terrain.known_to_planner:
        return TerrainHeight([])
    # Known terrains draw nothing from the generator given here.
    return terrain.build(terrain.generator(np.random.default_rng(0))).heights()


class TerrainHeight:
    """Ground height under a point [m]: the top of the highest box or slope
    covering it, else the floor (0).

    Args:
        boxes: ``(centre, half_size, pitch)`` from :func:`terrain_boxes`.

    A terrain of other geometry returns a subclass from
    :meth:`Terrain.heights` that overrides ``__call__`` and keeps ``boxes``
    empty (planners then skip their box-edge foothold tests).
    """

    def __init__(self, boxes: list[Box]) -> None:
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
