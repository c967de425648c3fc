"""The geometric primitives of a scene on the host (NumPy, no Taichi): boxes, polygons, wall polylines, and the
point-in-region tests behind them.

Every test takes points ``[count, 2]`` (x, z) in metres and returns a boolean mask ``[count]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def inside_box(points: np.ndarray, x_min: float, x_max: float, z_min: float, z_max: float) -> np.ndarray:
    x, z = points[:, 0], points[:, 1]
    return (x >= x_min) & (x <= x_max) & (z >= z_min) & (z <= z_max)


def inside_polygon(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Even–odd rule by horizontal ray casting; ``vertices`` ``[k, 2]``, open or closed, any orientation."""
    vertices = np.asarray(vertices, dtype=float)
    x, z = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), dtype=bool)
    x0, z0 = vertices[:, 0], vertices[:, 1]
    x1, z1 = np.roll(x0, -1), np.roll(z0, -1)
    for ax, az, bx, bz in zip(x0, z0, x1, z1):
        if az == bz:
            continue
        crosses = (az > z) != (bz > z)
        x_cross = ax + (z - az) * (bx - ax) / (bz - az)
        inside ^= crosses & (x < x_cross)
    return inside


def right_of_polyline(points: np.ndarray, vertices: np.ndarray, thickness: float) -> np.ndarray:
    """Points within ``thickness`` of an open polyline and on the right-hand side of its direction of travel.

    The side is taken from the nearest segment; at a convex outer corner both adjacent segments agree,
    so the solid wraps round the corner.
    """
    vertices = np.asarray(vertices, dtype=float)
    best_distance = np.full(len(points), np.inf)
    best_side = np.zeros(len(points))
    for a, b in zip(vertices[:-1], vertices[1:]):
        ab = b - a
        length2 = float(ab @ ab)
        t = np.clip(((points - a) @ ab) / length2, 0.0, 1.0)
        foot = a + t[:, None] * ab
        distance = np.linalg.norm(points - foot, axis=1)
        side = ab[0] * (points[:, 1] - a[1]) - ab[1] * (points[:, 0] - a[0])  # > 0: left of travel
        closer = distance < best_distance - 1e-12
        tie = np.abs(distance - best_distance) <= 1e-12
        best_side = np.where(closer, side, np.where(tie, np.minimum(best_side, side), best_side))
        best_distance = np.minimum(best_distance, distance)
    return (best_distance <= thickness) & (best_side < 0.0)


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle [m]; ``contains`` includes the boundary."""

    x_min: float
    x_max: float
    z_min: float
    z_max: float

    def contains(self, points: np.ndarray) -> np.ndarray:
        return inside_box(points, self.x_min, self.x_max, self.z_min, self.z_max)

    def corners(self) -> np.ndarray:
        """The four corners [4, 2] [m], counter-clockwise from (x_min, z_min)."""
        return np.array([[self.x_min, self.z_min], [self.x_max, self.z_min], [self.x_max, self.z_max],
                         [self.x_min, self.z_max]], dtype=float)


@dataclass(frozen=True, eq=False)
class Polygon:
    """A closed polygon, vertices [k, 2] [m] in either orientation (the last joins the first)."""

    points: np.ndarray

    def contains(self, points: np.ndarray) -> np.ndarray:
        return inside_polygon(points, self.points)

    def corners(self) -> np.ndarray:
        return np.asarray(self.points, dtype=float)


@dataclass(frozen=True, eq=False)
class Polyline:
    """An open line of vertices [k, 2] [m] whose solid side is on the right of the direction of travel."""

    points: np.ndarray

    def solid(self, points: np.ndarray, thickness: float) -> np.ndarray:
        """Points within ``thickness`` [m] of the line on its solid side."""
        return right_of_polyline(points, np.asarray(self.points, float), thickness)


Region = Box | Polygon
Wall = Box | Polygon | Polyline


def wall_segments(walls: list[Wall]) -> np.ndarray:
    """The surfaces of ``walls`` as segments [k, 2, 2] [m]: box and polygon edges, polyline pieces."""
    segments = []
    for wall in walls:
        if isinstance(wall, Polyline):
            points = np.asarray(wall.points, float)
            segments.extend(zip(points[:-1], points[1:]))
        else:
            points = wall.corners()
            segments.extend(zip(points, np.roll(points, -1, axis=0)))
    return np.array(segments, dtype=float).reshape(-1, 2, 2)
