"""Rigid blocks as particle clusters, on the host (docs/physics.md §5.2): lattice filling, mass properties, placement.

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
    release_time: float  # [s] held in place until then
    solid: bool = False  # fixed and solid to the water (an MPS wall); else porous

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
                    density: float, velocity, angular_velocity: float, fixed: bool,
                    release_time: float, solid: bool = False) -> BlockShape:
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
                      np.asarray(velocity, float), float(angular_velocity), fixed, release_time, solid)


def polygon_shape(name: str, points, angle: float, spacing: float, *, density: float, velocity,
                  angular_velocity: float, fixed: bool, release_time: float, solid: bool = False) -> BlockShape:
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
                      np.asarray(velocity, float), float(angular_velocity), fixed, release_time, solid)


def row_shapes(name: str, start, end, width: float, height: float, spacing: float, *, count: int, gap: float,
               offset: float, clearance: float, layers: int, stagger: bool, density: float, velocity,
               angular_velocity: float, fixed: bool, release_time: float, solid: bool = False) -> list[BlockShape]:
    """Equal ``width`` × ``height`` rectangles side by side on the line ``start`` → ``end`` [m], resting on its left
    side, layer by layer (``count`` per layer, 0 = as many as fit; ``gap`` between blocks, the first ``offset``
    from start, the first layer ``clearance`` off the line). Block ``i`` of layer ``j`` is ``<name>_<j>_<i>``.

    A staggered (odd) layer is shifted by half a block and holds one block fewer than the layer below it.
    """
    start, end = np.asarray(start, float), np.asarray(end, float)
    length = float(np.linalg.norm(end - start))
    tangent = (end - start) / length
    normal = np.array([-tangent[1], tangent[0]])  # left of travel
    angle = float(np.arctan2(tangent[1], tangent[0]))
    pitch = width + gap
    shapes_: list[BlockShape] = []
    below = None
    for layer in range(layers):
        staggered = stagger and layer % 2 == 1
        shift = offset + (0.5 * pitch if staggered else 0.0)
        fit = int(np.floor((length - shift + gap) / pitch + 1e-9))
        per_layer = min(count, fit) if count else fit
        if staggered and below is not None:
            per_layer = min(per_layer, below - 1)  # brickwork: a shifted layer never overhangs the layer below
        below = per_layer if not staggered else below
        for index in range(per_layer):
            along = shift + index * pitch + 0.5 * width
            across = clearance + (layer + 0.5) * height
            center = start + along * tangent + across * normal
            shapes_.append(rectangle_shape(
                f"{name}_{layer}_{index}", center, width, height, angle, spacing, density=density, velocity=velocity,
                angular_velocity=angular_velocity, fixed=fixed, release_time=release_time, solid=solid))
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
