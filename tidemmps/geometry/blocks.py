"""Rigid blocks as particle clusters, on the host (physics.md §5.2): lattice filling, mass properties, placement.

A block's particles sit on a square lattice of spacing d0 in the block's own frame; ``offsets`` are the body-frame
vectors q⁰_k from the mass centroid. Per unit width, every particle carries m_k = ρ_blk d0², so

    M = Σ m_k,   I = Σ m_k (|q⁰_k|² + d0²/6)

(the d0²/6 is the polar inertia of each particle's square cell; with it, a rectangle's I equals M (W² + H²)/12
exactly). World positions are always r_k = r_G + R(θ) q⁰_k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tidemmps.geometry import shapes


def rotation(angle: float) -> np.ndarray:
    """R(θ) [2, 2], counter-clockwise."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True, eq=False)
class BlockShape:
    """One block: body-frame particle offsets and outline [m], initial pose and motion, material.

    ``offsets`` [n, 2] and ``outline`` [m, 2] are relative to the mass centroid in the body frame; ``center`` [m],
    ``angle`` [rad], ``velocity`` [m/s], ``angular_velocity`` [rad/s] are the initial state.
    """

    name: str
    offsets: np.ndarray
    outline: np.ndarray
    spacing: float
    density: float
    center: np.ndarray
    angle: float
    velocity: np.ndarray
    angular_velocity: float
    fixed: bool
    release_time: float = 0.0  # [s] held in place until then

    @property
    def particle_count(self) -> int:
        return len(self.offsets)

    @property
    def particle_mass(self) -> float:
        """m_k = ρ d0² [kg/m]."""
        return self.density * self.spacing**2

    @property
    def mass(self) -> float:
        """M [kg/m]."""
        return self.particle_mass * self.particle_count

    @property
    def inertia(self) -> float:
        """I about the centroid [kg m²/m]."""
        q2 = np.einsum("ij,ij->i", self.offsets, self.offsets)
        return float(self.particle_mass * np.sum(q2 + self.spacing**2 / 6.0))

    @property
    def bounding_radius(self) -> float:
        """Largest centroid-to-particle distance plus d0/2 [m]."""
        return float(np.max(np.linalg.norm(self.offsets, axis=1)) + 0.5 * self.spacing)

    def particle_positions(self, center=None, angle=None) -> np.ndarray:
        """World positions [n, 2] [m] at a pose (default: the initial one)."""
        center = self.center if center is None else np.asarray(center, float)
        angle = self.angle if angle is None else angle
        return center + self.offsets @ rotation(angle).T

    def world_outline(self, center=None, angle=None) -> np.ndarray:
        center = self.center if center is None else np.asarray(center, float)
        angle = self.angle if angle is None else angle
        return center + self.outline @ rotation(angle).T


def whole_spacings(length: float, spacing: float) -> int | None:
    """``length / spacing`` as an integer if it is one to within 1 % of a spacing, else ``None``."""
    count = round(length / spacing)
    return count if count >= 1 and abs(length / spacing - count) <= 0.01 else None


def rectangle_shape(name: str, center, width: float, height: float, angle: float, spacing: float, *,
                    density: float, velocity=(0.0, 0.0), angular_velocity: float = 0.0,
                    fixed: bool = False, release_time: float = 0.0) -> BlockShape:
    """A ``width`` × ``height`` rectangle of particles (sides whole multiples of ``spacing``), centroid at ``center``."""
    nx, nz = whole_spacings(width, spacing), whole_spacings(height, spacing)
    if nx is None or nz is None:
        raise ValueError(f"block {name!r}: width and height must be whole multiples of d0 = {spacing:g} m "
                         f"(got {width:g} x {height:g})")
    i, k = np.meshgrid(np.arange(nx), np.arange(nz), indexing="ij")
    offsets = np.column_stack([(i.ravel() + 0.5 - 0.5 * nx) * spacing, (k.ravel() + 0.5 - 0.5 * nz) * spacing])
    w, h = 0.5 * nx * spacing, 0.5 * nz * spacing
    outline = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
    return BlockShape(name, offsets, outline, spacing, density, np.asarray(center, float), float(angle),
                      np.asarray(velocity, float), float(angular_velocity), fixed, release_time)


def polygon_shape(name: str, points, angle: float, spacing: float, *, density: float, velocity=(0.0, 0.0),
                  angular_velocity: float = 0.0, fixed: bool = False, release_time: float = 0.0) -> BlockShape:
    """Lattice sites (i + ½) d0 from the outline's lower-left corner that lie inside ``points``, rotated by ``angle``
    about their centroid."""
    points = np.asarray(points, float)
    low, high = points.min(axis=0), points.max(axis=0)
    n = np.maximum(1, np.ceil((high - low) / spacing).astype(int))
    i, k = np.meshgrid(np.arange(n[0]), np.arange(n[1]), indexing="ij")
    sites = low + (np.column_stack([i.ravel(), k.ravel()]) + 0.5) * spacing
    sites = sites[shapes.inside_polygon(sites, points)]
    if len(sites) == 0:
        raise ValueError(f"block {name!r}: the outline holds no particle at d0 = {spacing:g} m")
    centroid = sites.mean(axis=0)
    return BlockShape(name, sites - centroid, points - centroid, spacing, density, centroid, float(angle),
                      np.asarray(velocity, float), float(angular_velocity), fixed, release_time)


def row_shapes(row, spacing: float) -> list[BlockShape]:
    """The blocks of a ``[[block_row]]``: rectangles resting on the left of the line start → end, layer by layer.

    A staggered (odd) layer is shifted by half a block and holds one block fewer than the layer below it.
    """
    start, end = np.asarray(row.start, float), np.asarray(row.end, float)
    length = float(np.linalg.norm(end - start))
    tangent = (end - start) / length
    normal = np.array([-tangent[1], tangent[0]])  # left of travel
    angle = float(np.arctan2(tangent[1], tangent[0]))
    pitch = row.width + row.gap
    shapes_: list[BlockShape] = []
    below = None
    for layer in range(row.layers):
        staggered = row.stagger and layer % 2 == 1
        shift = row.offset + (0.5 * pitch if staggered else 0.0)
        fit = int(np.floor((length - shift + row.gap) / pitch + 1e-9))
        count = min(row.count, fit) if row.count else fit
        if staggered and below is not None:
            count = min(count, below - 1)  # brickwork: a shifted layer never overhangs the layer below
        below = count if not staggered else below
        for index in range(count):
            along = shift + index * pitch + 0.5 * row.width
            across = row.clearance + (layer + 0.5) * row.height
            center = start + along * tangent + across * normal
            shapes_.append(rectangle_shape(
                f"{row.name}_{layer}_{index}", center, row.width, row.height, angle, spacing,
                density=row.density, velocity=row.velocity, angular_velocity=row.angular_velocity, fixed=row.fixed,
                release_time=row.release_time))
    return shapes_


def support_points(points, spacing: float) -> np.ndarray:
    """Disc centres [k, 2] [m] every ``spacing`` along a polyline, both ends included, no duplicate at corners."""
    vertices = np.asarray(points, float)
    out = [vertices[0]]
    for a, b in zip(vertices[:-1], vertices[1:]):
        length = float(np.linalg.norm(b - a))
        count = max(1, int(round(length / spacing)))
        t = np.arange(1, count + 1) / count
        out.extend(a + t[:, None] * (b - a))
    return np.array(out)


def block_spacing(scene) -> float:
    """d0 [m]: ``dem.particle_spacing``, or the MPS spacing when that is 0."""
    return scene.dem.particle_spacing or scene.mps.particle_spacing


def block_shape(entry, spacing: float) -> list[BlockShape]:
    """The block of one ``[[block]]`` entry, as a one-element list (like :func:`row_shapes`)."""
    common = dict(density=entry.density, velocity=entry.velocity, angular_velocity=entry.angular_velocity,
                  fixed=entry.fixed, release_time=entry.release_time)
    angle = float(np.radians(entry.angle_deg))
    if entry.kind == "rectangle":
        return [rectangle_shape(entry.name, entry.center, entry.width, entry.height, angle, spacing, **common)]
    return [polygon_shape(entry.name, entry.points, angle, spacing, **common)]


def block_shapes(scene) -> list[BlockShape]:
    """Every block of the scene, ``[[block]]`` entries first, then the ``[[block_row]]`` blocks, in file order."""
    d0 = block_spacing(scene)
    out: list[BlockShape] = []
    for entry in scene.block:
        out.extend(block_shape(entry, d0))
    for row in scene.block_row:
        out.extend(row_shapes(row, d0))
    return out


def wall_segments(scene) -> np.ndarray:
    """Wall surfaces as segments [k, 2, 2] [m]: box and polygon edges, polyline pieces. Blocks touch these."""
    segments = []
    for wall in scene.wall:
        if wall.kind == "polyline":
            points = np.asarray(wall.points, float)
            segments.extend(zip(points[:-1], points[1:]))
        else:
            points = np.asarray(wall.corners(), float)
            segments.extend(zip(points, np.roll(points, -1, axis=0)))
    return np.array(segments, dtype=float).reshape(-1, 2, 2)


def upward_chains(outline, min_normal_z: float = 0.1) -> list[np.ndarray]:
    """The runs of consecutive edges of a closed outline whose outward normal points up (n_z > ``min_normal_z``):
    a mound's crest and slopes, without its base or vertical sides. Each run as a polyline [k, 2]."""
    a = np.asarray(outline, float)
    b = np.roll(a, -1, axis=0)
    twice_area = np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1])
    edge = b - a
    normal_z = -edge[:, 0] * (1.0 if twice_area > 0 else -1.0) / np.linalg.norm(edge, axis=1)
    up = normal_z > min_normal_z
    if up.all():
        return [np.vstack([a, a[:1]])]
    start = int(np.flatnonzero(~up)[0])  # walk the outline from an edge that is not up
    chains, current = [], []
    for step in range(1, len(a) + 1):
        k = (start + step) % len(a)
        if up[k]:
            current = current or [a[k]]
            current.append(b[k])
        elif current:
            chains.append(np.array(current))
            current = []
    if current:
        chains.append(np.array(current))
    return chains


def scene_support_points(scene) -> np.ndarray:
    """Centres [k, 2] [m] of every ``[[support]]`` disc and of the support discs on mounds with ``supports``."""
    d0 = block_spacing(scene)
    rows = [support_points(s.points, s.spacing or d0) for s in scene.support]
    for mound in scene.mound:
        if mound.supports:
            rows += [support_points(chain, d0) for chain in upward_chains(mound.points)]
    return np.concatenate(rows) if rows else np.zeros((0, 2))
