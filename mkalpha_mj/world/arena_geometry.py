"""The plain-geometry elements of an arena, and point tests against polygons (paper §4, §6).

Walls are oriented boxes, prisms convex polygons extruded upwards (meshes in
MJCF), obstacles the elements placed anew every episode
(:mod:`mkalpha_mj.world.placement`); :mod:`mkalpha_mj.world.arenas` builds arenas from
them. No MuJoCo here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = ["ObstacleSpec", "Prism", "Wall", "points_in_polygon", "polygon_distance"]


@dataclass(frozen=True)
class Wall:
    """A static oriented box, standing on the floor.

    Attributes:
        name: Unique element name.
        center: (x, y) of its centre in metres.
        half_size: Half extents (hx, hy) along its own axes.
        height: Full height in metres.
        yaw: Rotation about +z in radians.
    """

    name: str
    center: tuple[float, float]
    half_size: tuple[float, float]
    height: float
    yaw: float = 0.0


@dataclass(frozen=True)
class Prism:
    """A static convex polygon extruded upwards (a mesh in MJCF).

    Attributes:
        name: Unique element name.
        vertices: Counter-clockwise (x, y) corners in world coordinates.
        height: Full height in metres.
    """

    name: str
    vertices: tuple[tuple[float, float], ...]
    height: float


@dataclass(frozen=True)
class ObstacleSpec:
    """An obstacle whose position is chosen per episode.

    Attributes:
        name: Unique element name.
        shape: ``"cylinder"`` (``size[0]`` is the radius) or ``"box"`` (half sizes).
        size: Radius twice, or half sizes (hx, hy).
        height: Full height in metres.
        motion: ``fixed`` (stays put), ``moving`` (slides on a path during the
            episode) or ``loose`` (a free body the robot can push).
        mass: Mass in kg of a loose obstacle.
    """

    name: str
    shape: Literal["cylinder", "box"]
    size: tuple[float, float]
    height: float
    motion: Literal["fixed", "moving", "loose"]
    mass: float = 0.2

    @property
    def radius(self) -> float:
        """Radius of the circle that encloses the obstacle's footprint."""
        return self.size[0] if self.shape == "cylinder" else math.hypot(*self.size)


def points_in_polygon(points: np.ndarray, polygon: Sequence[tuple[float, float]]) -> np.ndarray:
    """Even-odd test of each point against a simple polygon."""
    pts = np.atleast_2d(points)
    poly = np.asarray(polygon, dtype=float)
    x, y = pts[:, 0][:, None], pts[:, 1][:, None]
    x0, y0 = poly[:, 0][None, :], poly[:, 1][None, :]
    x1, y1 = np.roll(poly[:, 0], -1)[None, :], np.roll(poly[:, 1], -1)[None, :]
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    hit = crosses & (x < x_at)
    return np.asarray(np.count_nonzero(hit, axis=1) % 2 == 1)


def polygon_distance(points: np.ndarray, polygon: Sequence[tuple[float, float]]) -> np.ndarray:
    """Distance from each point to a polygon (0 inside)."""
    pts = np.atleast_2d(points)
    poly = np.asarray(polygon, dtype=float)
    a = poly[None, :, :]
    b = np.roll(poly, -1, axis=0)[None, :, :]
    p = pts[:, None, :]
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.sum(ab * ab, axis=-1), 0.0, 1.0)
    closest = a + t[..., None] * ab
    dist = np.linalg.norm(p - closest, axis=-1).min(axis=1)
    return np.where(points_in_polygon(pts, polygon), 0.0, dist)
